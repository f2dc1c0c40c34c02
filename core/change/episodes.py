"""Validation episodes rendered from the kitchens: expert trajectories and robot-only trajectories."""

from __future__ import annotations

import hashlib
import json
import pickle
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from core.change.ground_truth import Episode, EpisodeKind, TruthConfig, changed_objects
from core.types import ProgressCallback

ALL_SETTINGS = (
    ("kitchen1", "cabinet"),
    ("kitchen1", "knife"),
    ("kitchen1", "pan"),
    ("kitchen2", "shelf"),
    ("kitchen2", "pot"),
    ("kitchen2", "fridge"),
)


@dataclass(frozen=True)
class EpisodeConfig:
    """Which validation episodes to render.

    Per (kitchen, target) setting: ``expert`` episodes run the scripted expert (objects move) and
    ``robot_only`` episodes run random end-effector motions of ``robot_only_scale`` of the full
    action range with the gripper open from the prior reset next to the target, so the arm moves
    near the objects. A robot-only draw that happens to move an object is redrawn (up to
    ``redraws`` times) with the next seed; one that still moves it is kept as an expert-like episode.
    """

    settings: tuple[tuple[str, str], ...] = ALL_SETTINGS
    expert: int = 1
    robot_only: int = 1
    steps: int = 20
    image_size: int = 128
    seed: int = 6000
    robot_only_scale: float = 0.6
    redraws: int = 3


def _record(env, frames, segmentation, states) -> None:
    rendered = env.render_camera(env.policy_camera, segmentation=True)
    frames.append(rendered["rgb"])
    segmentation.append(rendered["segmentation"])
    for label, state in env.objects.split(env.objects.object_state(env.data)).items():
        states[label].append(state.copy())


def render_episode(env, kind: EpisodeKind, seed: int, steps: int, robot_only_scale: float) -> Episode:
    """Reset ``env`` with ``seed`` and run one episode of ``kind``, recording the policy camera's
    RGB and segmentation (geom ids) and every object's state at each step."""
    from core.kitchen import layout
    from core.kitchen.experts import expert_policy

    observation, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    policy = expert_policy(env) if kind == "expert" else None
    frames: list[np.ndarray] = []
    segmentation: list[np.ndarray] = []
    states: dict[str, list[np.ndarray]] = {label: [] for label in env.objects.labels}
    _record(env, frames, segmentation, states)
    for _ in range(steps):
        if policy is not None:
            action = np.asarray(policy(observation, info), dtype=np.float32)
        else:
            action = rng.uniform(-robot_only_scale, robot_only_scale, size=7).astype(np.float32)
            action[6] = -1.0
        observation, _, _, _, info = env.step(action)
        _record(env, frames, segmentation, states)
    return Episode(
        kind=kind,
        kitchen=env.kitchen,
        target=env.target,
        frames=np.stack(frames),
        segmentation=np.stack(segmentation),
        robot_geoms=np.asarray(env.objects.robot_geoms),
        object_geoms={label: np.asarray(env.objects.geoms[label]) for label in env.objects.labels},
        object_states={label: np.stack(values) for label, values in states.items()},
        kinds={label: layout.OBJECTS[label].kind for label in env.objects.labels},
    )


def render_episodes(
    config: EpisodeConfig,
    truth: TruthConfig = TruthConfig(),
    progress: ProgressCallback | None = None,
    show_bar: bool = False,
) -> list[Episode]:
    """Every episode of ``config``, expert ones first within each setting."""
    from core.kitchen import AlanKitchenEnv

    total = len(config.settings) * (config.expert + config.robot_only)
    bar = tqdm(total=total, desc="render episodes", unit="episode", disable=not show_bar)
    episodes: list[Episode] = []
    for setting_index, (kitchen, target) in enumerate(config.settings):
        env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=config.image_size,
                             episode_length=config.steps)
        base = config.seed + 1000 * setting_index
        for number in range(config.expert):
            episodes.append(render_episode(env, "expert", base + number, config.steps, config.robot_only_scale))
            bar.update(1)
        for number in range(config.robot_only):
            for draw in range(config.redraws + 1):
                seed = base + 500 + number * (config.redraws + 1) + draw
                episode = render_episode(env, "robot_only", seed, config.steps, config.robot_only_scale)
                if not changed_objects(episode, truth).any():
                    break
            if changed_objects(episode, truth).any():
                episode.kind = "expert"
            episodes.append(episode)
            bar.update(1)
        env.close()
        if progress is not None:
            progress({"kind": "change_episodes", "done": bar.n, "total": total})
    bar.close()
    return episodes


def load_episodes(
    config: EpisodeConfig,
    cache_dir: Path,
    truth: TruthConfig = TruthConfig(),
    progress: ProgressCallback | None = None,
    show_bar: bool = False,
) -> list[Episode]:
    """The episodes from ``cache_dir`` when rendered before with the same configs, else render and cache them."""
    key = json.dumps({"episodes": asdict(config), "truth": asdict(truth)}, sort_keys=True)
    path = cache_dir / f"change-episodes-{hashlib.sha256(key.encode()).hexdigest()[:12]}.pkl"
    if path.exists():
        with path.open("rb") as handle:
            return pickle.load(handle)
    episodes = render_episodes(config, truth, progress, show_bar)
    cache_dir.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp")
    with temporary.open("wb") as handle:
        pickle.dump(episodes, handle, protocol=pickle.HIGHEST_PROTOCOL)
    temporary.replace(path)
    return episodes
