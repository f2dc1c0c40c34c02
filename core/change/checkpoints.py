"""Where the segmenter lives on disk: train-and-save, load, and load-or-train on first need."""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import torch

from core.change.dataset import DatasetConfig, SegmentationSet, load_split
from core.change.segmenter import RobotSegmenter, read_segmenter, save_segmenter
from core.change.training import TrainConfig, mask_iou, train_segmenter
from core.types import ProgressCallback

SHIPPED_CHECKPOINT = Path(__file__).parent / "weights" / "segmenter.pt"
"""The checkpoint shipped with the code, so that a fresh install can explore at once."""


def model_path(data_dir: Path) -> Path:
    """``<data_dir>/models/segmenter.pt``: where ``alan segmenter train`` writes and the lab looks first."""
    return data_dir / "models" / "segmenter.pt"


def split_figures(model: RobotSegmenter, data: SegmentationSet) -> dict[str, Any]:
    """IoU figures of the model on a split, overall and per kitchen and per camera."""
    predicted = model.predict(data.frames)
    figures: dict[str, Any] = mask_iou(predicted, data.masks)
    for key, groups in (("kitchen", data.kitchens), ("camera", data.cameras)):
        figures[f"by_{key}"] = {
            str(name): mask_iou(predicted[groups == name], data.masks[groups == name])["iou"]
            for name in sorted(set(groups.tolist()))
        }
    return figures


def train_and_save(
    path: Path,
    data_dir: Path,
    dataset: DatasetConfig = DatasetConfig(),
    training: TrainConfig = TrainConfig(),
    command: str = "",
    progress: ProgressCallback | None = None,
    show_bar: bool = False,
) -> tuple[RobotSegmenter, dict[str, Any]]:
    """Render (or reuse the cached, under ``data_dir/cache``) splits, train m_phi, score it on val and test,
    save it to ``path``."""
    cache_dir = data_dir / "cache"
    started = time.perf_counter()
    splits = {split: load_split(dataset, split, cache_dir, progress, show_bar) for split in ("train", "val", "test")}
    rendered = time.perf_counter()

    epochs = None
    if show_bar:
        from tqdm import tqdm

        epochs = tqdm(total=training.epochs, desc="train segmenter", unit="epoch")

    def report(event: dict[str, Any]) -> None:
        if epochs is not None:
            epochs.update(1)
            epochs.set_postfix(loss=f"{event['metrics']['loss']:.3f}", val_iou=f"{event['metrics']['iou']:.3f}")
        if progress is not None:
            progress(event)

    validation = (splits["val"].frames, splits["val"].masks)
    model, history = train_segmenter(
        splits["train"].frames, splits["train"].masks, training, validation=validation, progress=report
    )
    if epochs is not None:
        epochs.close()
    metadata = {
        "command": command,
        "dataset": asdict(dataset),
        "training": asdict(training),
        "sizes": {split: len(data) for split, data in splits.items()},
        "data_seeds": {split: dataset.seed(split) for split in splits},
        "val": split_figures(model, splits["val"]),
        "test": split_figures(model, splits["test"]),
        "val_iou": history[-1]["iou"],
        "history": history,
        "render_seconds": round(rendered - started, 1),
        "train_seconds": round(time.perf_counter() - rendered, 1),
        "torch": str(torch.__version__),
    }
    save_segmenter(model, path, metadata)
    return model, metadata


def lab_checkpoint(data_dir: Path) -> Path | None:
    """The segmenter checkpoint the lab uses: ``<data_dir>/models/segmenter.pt`` when it exists, else the
    shipped one when it exists, else None."""
    return next((path for path in (model_path(data_dir), SHIPPED_CHECKPOINT) if path.exists()), None)


def load_segmenter(data_dir: Path, device: torch.device | str = "cpu") -> RobotSegmenter:
    """The segmenter of ``lab_checkpoint(data_dir)``. Raises FileNotFoundError when there is none."""
    path = lab_checkpoint(data_dir)
    if path is None:
        raise FileNotFoundError(f"no segmenter checkpoint at {model_path(data_dir)} or {SHIPPED_CHECKPOINT}")
    return read_segmenter(path, device)[0]


def load_or_train_segmenter(
    data_dir: Path,
    progress: ProgressCallback | None = None,
    device: torch.device | str = "cpu",
    dataset: DatasetConfig = DatasetConfig(),
    training: TrainConfig = TrainConfig(),
    shipped: Path | None = SHIPPED_CHECKPOINT,
) -> RobotSegmenter:
    """The lab's segmenter: the trained one under ``data_dir``, else the ``shipped`` one; when neither
    exists, train one now (rendering its data, reporting progress events) and save it under ``data_dir``."""
    path = model_path(data_dir)
    for candidate in (path, shipped):
        if candidate is not None and candidate.exists():
            return read_segmenter(candidate, device)[0]
    model, _ = train_and_save(path, data_dir, dataset, training, command="load_or_train_segmenter", progress=progress)
    return model.to(device).eval()
