"""phi's own training data: random play in a kitchen, the same for every method (so no method's data shapes phi).

The ``tcn`` encoder (``contrastive.py``) is trained per kitchen on this dataset, never on a run's
exploration data: the run's frames are only searched by kNN. The dataset follows the exploration
protocol's random phase (``core.explore.rollout.RandomActor`` + ``collect_trajectory``: uniform
actions, continual play, objects left as the last trajectory left them) from every one of the
kitchen's targets' resets (the arm starts at each object's visual prior in turn), on seeds reserved
for phi (``PlayDataConfig.seed``, 30 000 and up) that no exploration run uses. Its ``provenance``
goes into the encoder cache's metadata; a cache with another provenance is retrained.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from core.types import Cancelled, ProgressCallback

PLAY_DATA_VERSION = 1
"""Bump when the way the dataset is generated changes: every cached encoder is then retrained."""


@dataclass(frozen=True)
class PlayDataConfig:
    """How many random-play trajectories per target reset, their length and image size, and the seeds.

    The default is 16 trajectories per target, 3 targets per kitchen: 48 trajectories of 20 steps
    (1 008 frames) at the paper preset's 128 x 128. Measured on the shared 2-core machine at load
    average about 9 (one torch thread): 258 s to render, 253 s to train the default encoder on it,
    once per kitchen. Target ``t``
    (its index in ``core.kitchen.layout.KITCHENS``) starts a fresh kitchen with reset seed
    ``seed + t``; trajectory ``i`` of it acts with ``np.random.SeedSequence([seed + t, i, 7])``.
    """

    trajectories_per_target: int = 16
    episode_length: int = 20
    image_size: int = 128
    seed: int = 30_000

    def __post_init__(self) -> None:
        assert self.trajectories_per_target >= 1 and self.episode_length >= 1, self
        assert self.image_size >= 16 and self.seed >= 0, self

    def seeds(self, kitchen: str) -> dict[str, int]:
        """Each target's reset seed."""
        from core.kitchen.layout import KITCHENS

        return {target: self.seed + index for index, target in enumerate(KITCHENS[kitchen])}

    def provenance(self, kitchen: str) -> dict[str, Any]:
        """What identifies the dataset (and so phi) of ``kitchen``: stored beside the trained encoder."""
        seeds = self.seeds(kitchen)
        return {"version": PLAY_DATA_VERSION, "kitchen": kitchen, "policy": "random", "reset_mode": "prior",
                "targets": list(seeds), "reset_seeds": list(seeds.values()),
                "trajectories": self.trajectories_per_target * len(seeds), **asdict(self)}


def _no_change(frames: np.ndarray) -> np.ndarray:
    """phi needs frames only: the trajectories are not labelled with f_c (an all-False (T+1, 1, 1) mask)."""
    return np.zeros((len(frames), 1, 1), dtype=bool)


def collect_play_data(kitchen: str, config: PlayDataConfig = PlayDataConfig(),
                      progress: ProgressCallback | None = None,
                      should_stop: Callable[[], bool] | None = None) -> list[np.ndarray]:
    """The kitchen's random-play dataset: one (episode_length + 1, S, S, 3) uint8 frame array per trajectory,
    target by target. Raises ``Cancelled`` once ``should_stop()`` is true."""
    from core.explore.rollout import RandomActor, collect_trajectory
    from core.kitchen import AlanKitchenEnv

    def check_stop() -> None:
        if should_stop is not None and should_stop():
            raise Cancelled("collecting phi's random-play data cancelled")

    emit = progress or (lambda event: None)
    seeds = config.seeds(kitchen)
    total = config.trajectories_per_target * len(seeds)
    trajectories: list[np.ndarray] = []
    for target, reset_seed in seeds.items():
        env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=config.image_size,
                             episode_length=config.episode_length, reset_mode="prior")
        try:
            for index in range(config.trajectories_per_target):
                check_stop()
                rng = np.random.default_rng(np.random.SeedSequence([reset_seed, index, 7]))
                actor = RandomActor(7, rng, check_stop)  # the kitchen's action: (7,) in [-1, 1]
                trajectory, _ = collect_trajectory(env, actor, _no_change, "random",
                                                   seed=reset_seed if index == 0 else None)
                trajectories.append(np.asarray(trajectory.frames))
                if len(trajectories) % 8 == 0 or len(trajectories) == total:
                    emit({"kind": "status",
                          "message": f"phi's random play in {kitchen}: {len(trajectories)}/{total} trajectories"})
        finally:
            env.close()
    return trajectories
