"""Synthetic worlds for the model tests. Pushing: a 'robot' square moved by the action pushes an 'object'
square; the change image marks where the object differs from its place at x_0 (the robot masked out).
Drawer: action[0] slides a bar open or shut while a robot square wanders; change is the bar's travel."""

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


def drawer_batch(batch: int, length: int, size: int = 32, change_size: int = 32, seed: int = 0,
                 action_dim: int = 7) -> dict[str, np.ndarray]:
    """Time-major batch like ``pushing_batch``: the bar's length moves by 3 * action[0] pixels a step
    (within [0, size]); the robot square moves by 3 * action[1:3]; change[t] marks the bar's pixels that
    differ from x_0. The most change comes from opening the bar all the way, every step."""
    assert change_size == size, (change_size, size)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (length, batch, action_dim)).astype(np.float32)
    opening = rng.uniform(4, 10, batch)
    robot = rng.uniform(0, size - ROBOT, (batch, 2))
    frames = np.empty((length + 1, batch, size, size, 3), dtype=np.uint8)
    change = np.zeros((length + 1, batch, size, size), dtype=np.float32)
    columns = np.arange(size)
    start = columns[None] < opening.astype(int)[:, None]
    for t in range(length + 1):
        bar = columns[None] < opening.astype(int)[:, None]
        frames[t] = (90, 90, 90)
        frames[t, :, 12:20] = np.where(bar[:, None, :, None], np.array([60, 190, 70], np.uint8),
                                       frames[t, :, 12:20])
        _paint(frames[t], robot, ROBOT, (40, 80, 230))
        change[t, :, 12:20] = (bar != start)[:, None, :]
        if t == length:
            break
        opening = np.clip(opening + 3.0 * actions[t, :, 0], 0, size)
        robot = np.clip(robot + 3.0 * actions[t, :, 1:3], 0, size - ROBOT)
    return {"frames": frames, "actions": actions, "change": change}


def train_world_model(config, updates: int, batch: int = 16, length: int = 10, seed: int = 0, world=pushing_batch):
    """A world model of ``config`` trained for ``updates`` steps on fresh ``world`` batches -> (model, losses)."""
    import torch

    from core.models import WorldModel, batch_to_tensors

    torch.manual_seed(seed)
    model = WorldModel(config, "cpu")
    losses = []
    for step in range(updates):
        data = world(batch, length, size=config.obs_size, change_size=config.change_size,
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


@cache
def trained_drawer_world_model():
    """A tiny world model trained on the drawer world long enough (150 updates) that its imagined change
    depends on the actions; once per session."""
    from core.models import WorldModelConfig

    return train_world_model(WorldModelConfig.tiny(), updates=150, batch=16, length=10, seed=0, world=drawer_batch)
