"""Loading what reaching needs from a finished exploration run: its config, world model, f_c, data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from core.goals.reach import RunContext
from core.runtime import select_device
from core.types import ProgressCallback, ReplaySource


def load_run_context(run_id: int, source: ReplaySource, *, data_dir: Path, device: torch.device | str | None = None,
                     progress: ProgressCallback | None = None) -> RunContext:
    """The run's saved config and last checkpoint (``<data_dir>/runs/<run_id>/``), its exploration
    trajectories from ``source`` (goal-phase trajectories excluded) and its change labeller.

    Raises FileNotFoundError when the run has no saved config or checkpoint yet.
    """
    from core.change import change_images
    from core.change.checkpoints import load_or_train_segmenter
    from core.explore.checkpoint import CHECKPOINT_NAME, CONFIG_NAME, load_checkpoint, load_config
    from core.models import WorldModel

    directory = data_dir / "runs" / str(run_id)
    for name in (CONFIG_NAME, CHECKPOINT_NAME):
        if not (directory / name).exists():
            raise FileNotFoundError(f"run {run_id} has no {name} in {directory}: has it explored yet?")
    config = load_config(directory)
    checkpoint = load_checkpoint(directory)
    assert checkpoint is not None, directory
    device = select_device(str(device) if device is not None else config.device)
    world_model = WorldModel(config.world_model, device)
    world_model.load_training_state(checkpoint["agent"]["world_model"])
    world_model.eval()
    segmenter = load_or_train_segmenter(data_dir, progress=progress, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    def make_env():
        from core.kitchen import AlanKitchenEnv

        return AlanKitchenEnv(kitchen=config.kitchen, target=config.target, image_size=config.env.image_size,
                              episode_length=config.env.episode_length, reset_mode=config.env.reset_mode,
                              controller=config.env.controller)

    trajectories = [(index, source.load(run_id, index)) for index in range(source.count(run_id))]
    return RunContext(
        run_id=run_id, kitchen=config.kitchen, target=config.target, method=config.method, seed=config.seed,
        world_model=world_model, cem=config.planner.cem, labeller=labeller, make_env=make_env,
        trajectories=[(index, trajectory) for index, trajectory in trajectories if trajectory.phase != "goal"],
        data_dir=data_dir,
    )
