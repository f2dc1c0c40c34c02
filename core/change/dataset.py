"""Segmenter data rendered from the kitchens: random arm and object states, both cameras, GT robot masks."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from core.types import ProgressCallback

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class DatasetConfig:
    """How many random configurations each split renders per kitchen, and from which seed.

    Every configuration gives one frame per camera, so a split holds
    ``2 kitchens x 2 cameras x configurations`` frames. Splits never share a seed. A share
    ``near_objects`` of the arm configurations is drawn near the objects (the rest anywhere in
    joint space); the gripper is open or closed with equal odds (the kitchen's arm sampler decides).
    """

    kitchens: tuple[str, ...] = ("kitchen1", "kitchen2")
    image_size: int = 128
    train_configurations: int = 300
    val_configurations: int = 30
    test_configurations: int = 30
    train_seed: int = 1000
    val_seed: int = 2000
    test_seed: int = 3000
    near_objects: float = 0.5

    def configurations(self, split: str) -> int:
        return {"train": self.train_configurations, "val": self.val_configurations,
                "test": self.test_configurations}[split]

    def seed(self, split: str) -> int:
        return {"train": self.train_seed, "val": self.val_seed, "test": self.test_seed}[split]


@dataclass
class SegmentationSet:
    """Frames (N, H, W, 3) uint8 with robot masks (N, H, W) bool and, per frame, its kitchen and camera."""

    frames: np.ndarray
    masks: np.ndarray
    kitchens: np.ndarray
    cameras: np.ndarray

    def __post_init__(self) -> None:
        count = len(self.frames)
        assert self.frames.ndim == 4 and self.frames.dtype == np.uint8, (self.frames.shape, self.frames.dtype)
        assert self.masks.shape == self.frames.shape[:3] and self.masks.dtype == bool, self.masks.shape
        assert self.kitchens.shape == (count,) and self.cameras.shape == (count,), (self.kitchens.shape, count)

    def __len__(self) -> int:
        return len(self.frames)


def render_split(
    config: DatasetConfig, split: str, progress: ProgressCallback | None = None, show_bar: bool = False
) -> SegmentationSet:
    """Render one split: for every kitchen, ``configurations(split)`` random scenes seen by both cameras."""
    from core.kitchen import KITCHENS, AlanKitchenEnv

    count = config.configurations(split)
    total = count * len(config.kitchens)
    frames, masks, kitchens, cameras = [], [], [], []
    bar = tqdm(total=total, desc=f"render {split}", unit="scene", disable=not show_bar)
    for kitchen_index, kitchen in enumerate(config.kitchens):
        rng = np.random.default_rng([config.seed(split), kitchen_index])
        env = AlanKitchenEnv(kitchen=kitchen, target=KITCHENS[kitchen][0], image_size=config.image_size)
        env.reset(seed=int(rng.integers(2**31)))
        for _ in range(count):
            env.randomize_objects(rng)
            env.randomize_arm(rng, near_objects=bool(rng.random() < config.near_objects))
            for camera in env.cameras:
                # One call for both: the colour pass and the segmentation pass of the same state
                rendered = env.render_camera(camera, size=config.image_size, segmentation=True)
                frames.append(rendered["rgb"])
                masks.append(np.isin(rendered["segmentation"], env.objects.robot_geoms))
                kitchens.append(kitchen)
                cameras.append(camera)
            bar.update(1)
            if progress is not None:
                progress({"kind": "segmenter_render", "split": split, "done": bar.n, "total": total})
        env.close()
    bar.close()
    return SegmentationSet(np.stack(frames), np.stack(masks).astype(bool), np.array(kitchens), np.array(cameras))


def _cache_path(cache_dir: Path, config: DatasetConfig, split: str) -> Path:
    key = json.dumps({"split": split, "config": asdict(config)}, sort_keys=True)
    digest = hashlib.sha256(key.encode()).hexdigest()[:12]
    return cache_dir / f"segmenter-{split}-{digest}.npz"


def load_split(
    config: DatasetConfig,
    split: str,
    cache_dir: Path,
    progress: ProgressCallback | None = None,
    show_bar: bool = False,
) -> SegmentationSet:
    """The split from ``cache_dir`` when it was rendered before with the same config, else render and cache it."""
    assert split in SPLITS, split
    path = _cache_path(cache_dir, config, split)
    if path.exists():
        with np.load(path) as archive:
            masks = np.unpackbits(archive["masks"], axis=-1)[..., : archive["frames"].shape[2]].astype(bool)
            return SegmentationSet(archive["frames"], masks, archive["kitchens"], archive["cameras"])
    data = render_split(config, split, progress=progress, show_bar=show_bar)
    cache_dir.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(
        temporary,
        frames=data.frames,
        masks=np.packbits(data.masks, axis=-1),
        kitchens=data.kitchens,
        cameras=data.cameras,
    )
    temporary.replace(path)
    return data
