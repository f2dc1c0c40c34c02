"""A pushing world for the model tests: a 'robot' square moved by the action pushes an 'object' square;
the change image marks where the object differs from its place at x_0 (the robot masked out)."""

from __future__ import annotations

from functools import cache

import numpy as np

ROBOT, OBJECT = 4, 6


def _paint(frames: np.ndarray, corners: np.ndarray, side: int, colour: tuple[int, int, int]) -> None:
    for index, (y, x) in enumerate(corners.astype(int)):
        frames[index, y : y + side, x : x + side] = colour


def _object_mask(corners: np.ndarray, size: int) -> np.ndarray:
    mask = np.zeros((len(corners), size, size), dtype=bool)
    for index, (y, x) in enumerate(corners.astype(int)):
        mask[index, y : y + OBJECT, x : x + OBJECT] = True
    return mask


def pushing_batch(batch: int, length: int, size: int = 32, change_size: int = 32, seed: int = 0,
                  action_dim: int = 7, actions: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Time-major batch like ``ReplaySource.sample``: frames (L+1, B, S, S, 3) uint8, actions (L, B, A),
    change (L+1, B, C, C) float32 with change[0] all zero. Actions' first two dims move the robot by up to
    3 pixels; the object moves with the robot while they overlap."""
    assert change_size == size, (change_size, size)
    rng = np.random.default_rng(seed)
    if actions is None:
        actions = rng.uniform(-1, 1, (length, batch, action_dim)).astype(np.float32)
    assert actions.shape == (length, batch, action_dim), actions.shape
    high = size - OBJECT
    obj = rng.uniform(8, high - 8, (batch, 2))
    robot = np.clip(obj + rng.uniform(-7, 7, (batch, 2)), 0, size - ROBOT)
    frames = np.empty((length + 1, batch, size, size, 3), dtype=np.uint8)
    change = np.zeros((length + 1, batch, size, size), dtype=np.float32)
    start_mask = _object_mask(obj, size)
    for t in range(length + 1):
        frames[t] = (90, 90, 90)
        _paint(frames[t], obj, OBJECT, (220, 60, 40))
        _paint(frames[t], robot, ROBOT, (40, 80, 230))
        change[t] = _object_mask(obj, size) != start_mask
        if t == length:
            break
        move = 3.0 * actions[t, :, :2]
        new_robot = np.clip(robot + move, 0, size - ROBOT)
        overlap = np.all((new_robot < obj + OBJECT) & (new_robot + ROBOT > obj), axis=1)
        obj = np.where(overlap[:, None], np.clip(obj + (new_robot - robot), 0, high), obj)
        robot = new_robot
    return {"frames": frames, "actions": actions, "change": change}


def train_world_model(config, updates: int, batch: int = 16, length: int = 10, seed: int = 0):
    """A world model of ``config`` trained for ``updates`` steps on fresh pushing batches -> (model, losses)."""
    import torch

    from core.models import WorldModel, batch_to_tensors

    torch.manual_seed(seed)
    model = WorldModel(config, "cpu")
    losses = []
    for step in range(updates):
        data = pushing_batch(batch, length, size=config.obs_size, change_size=config.change_size,
                             seed=seed * 100_000 + step, action_dim=config.action_dim)
        metrics, _ = model.update(batch_to_tensors(data, model.device))
        losses.append(metrics)
    return model.eval(), losses


@cache
def trained_tiny_world_model():
    """The tiny world model trained for 80 updates on the pushing world, trained once per test session
    (shared by the model and the planning tests) -> (model, per-update metrics)."""
    from core.models import WorldModelConfig

    return train_world_model(WorldModelConfig.tiny(), updates=80, batch=16, length=10, seed=0)
