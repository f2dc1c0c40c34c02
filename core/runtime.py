"""Device selection, seeding and thread settings shared by every torch user in core.

``ALAN_DEVICE`` and ``ALAN_TORCH_THREADS`` are read here, not in ``server/settings.py``: they tune torch for
whoever runs core (the lab, a test, a script), and are the documented exceptions to "only the settings
read the environment".
"""

from __future__ import annotations

import os
import random

import numpy as np
import torch


def select_device(requested: str | None = None) -> torch.device:
    """CUDA when present (or when asked for), CPU otherwise; ``ALAN_DEVICE`` overrides."""
    name = requested or os.environ.get("ALAN_DEVICE") or ("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def seed_everything(seed: int) -> np.random.Generator:
    """Seed Python, NumPy and torch; returns a NumPy generator for the caller's own draws."""
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def configure_threads(threads: int | None = None) -> int:
    """Set torch's intra-op threads: ``threads``, else ``ALAN_TORCH_THREADS``, else half the cores (at least 1).

    Half, because the sampler and the trainer run torch at the same time in one process: on the 2-core
    machines two intra-op threads each oversubscribe the cores, and the paper-sized world-model update and
    CEM were measured about 25x slower than with one (docs/benchmarks.md). Returns the count in use.
    """
    count = threads or int(os.environ.get("ALAN_TORCH_THREADS", "0")) or max(1, (os.cpu_count() or 2) // 2)
    torch.set_num_threads(count)
    return count

