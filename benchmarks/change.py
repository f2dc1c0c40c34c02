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
        "change_ms_per_frame": 1000.0 * float(np.median(walls)) / len(frames),
        "change_cpu_ms_per_frame": 1000.0 * float(np.median(cpus)) / len(frames),
        "change_frames": float(len(frames)),
        "change_segmenter": weights,
    }
