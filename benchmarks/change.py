"""Change metric speed: f_c over a whole trajectory of kitchen frames, one segmenter pass for masks and Psi."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


def bench_segmenter(data_dir: Path):
    """The lab's segmenter (the one under ``data_dir``, or the shipped one) when there is one, else an
    untrained network of the default architecture: the cost of f_c does not depend on the weights."""
    from core.change import RobotSegmenter, SegmenterConfig
    from core.change.checkpoints import load_segmenter

    try:
        return load_segmenter(data_dir), "trained"
    except FileNotFoundError:
        return RobotSegmenter(SegmenterConfig()).eval(), "untrained (default architecture)"


def measure_change(frames: np.ndarray, data_dir: Path, repeats: int = 3) -> dict[str, float | str]:
    """Median wall (and process CPU) ms per frame of ``change_images(frames, reference="first")``.

    ``frames`` (T+1, H, W, 3) uint8 is one trajectory, labelled the way the loop labels it: every
    frame against the first, robot masks and Psi from one batched segmenter pass; the segmenter is the
    lab's under ``data_dir`` (``bench_segmenter``).
    """
    from core.change import ChangeConfig, change_images

    assert frames.ndim == 4 and frames.shape[-1] == 3 and frames.dtype == np.uint8, (frames.shape, frames.dtype)
    segmenter, weights = bench_segmenter(data_dir)
    config = ChangeConfig()
    change_images(frames, segmenter, config)  # warm-up: first calls allocate
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        change = change_images(frames, segmenter, config)
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    assert change.shape == (len(frames), config.change_size, config.change_size), change.shape
    return {
        **measure_change_features(frames, change, lambda x: change_images(x, segmenter, config), repeats),
        "change_ms_per_frame": 1000.0 * float(np.median(walls)) / len(frames),
        "change_cpu_ms_per_frame": 1000.0 * float(np.median(cpus)) / len(frames),
        "change_frames": float(len(frames)),
        "change_segmenter": weights,
    }


def measure_change_features(frames: np.ndarray, change: np.ndarray, labeller, repeats: int = 3) -> dict[str, float]:
    """Goal retrieval's phi = ``change`` for one stored trajectory (``frames`` and its c_t ``change``), median wall ms:
    read from the stored c_t, as reaching does, and recomputed from the frames by ``labeller`` (what it did before)."""
    from core.goals.features import ChangeFeatures
    from core.types import Trajectory

    steps = len(frames) - 1
    trajectory = Trajectory(frames=frames, actions=np.zeros((steps, 7), np.float32),
                            proprio=np.zeros((steps + 1, 1), np.float32), change=change,
                            change_sum=change.reshape(steps + 1, -1).sum(axis=1).astype(np.float32),
                            object_state=np.zeros((steps + 1, 1), np.float32))
    figures = {}
    for name, stored in (("stored", True), ("recomputed", False)):
        features = ChangeFeatures(labeller, stored_change=stored)
        walls = []
        for _ in range(repeats):
            wall = time.perf_counter()
            embedded = features.embed_trajectory(trajectory)
            walls.append(time.perf_counter() - wall)
        assert embedded.shape == (len(frames), change[0].size), embedded.shape
        figures[f"reach_change_{name}_ms_per_trajectory"] = 1000.0 * float(np.median(walls))
    return figures
