"""The science regression test: after a short training on random play, actions planned on the alan
objective move the target more than random actions do from the same start states.

It runs ``benchmarks/planner_probe.py``'s protocol at a CI size (64² frames, the tiny world model):
12 random trajectories of 10 steps in kitchen2 with the pot as the target (a push moves it, so ten
steps suffice for a planner to find one), 300 updates, then alan's planner and uniform random actions
each act from the same 12 fresh start states; f_c uses the shipped segmenter, as the lab does. The test asks for the planner's mean target
displacement to beat random's by a margin whose one-sided 95 % paired-bootstrap bound is above zero.
With fixed seeds the run is deterministic on a given machine; a regression in the world model, the
objective or the planner that leaves planning no better than random fails it.
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.planner_probe import probe

pytestmark = pytest.mark.slow

STARTS = 12


def _paired_lower_bound(differences: np.ndarray, confidence: float = 0.95, draws: int = 10_000) -> float:
    """One-sided bootstrap lower bound of the mean of paired differences."""
    rng = np.random.default_rng(0)
    means = rng.choice(differences, size=(draws, len(differences)), replace=True).mean(axis=1)
    return float(np.quantile(means, 1.0 - confidence))


def test_alan_planning_moves_the_target_more_than_random_actions(tmp_path):
    overrides = {
        "env": {"episode_length": 10},
        "schedule": {"batch_size": 8, "batch_length": 8, "awr_top_n": 4},
        "planner": {"cem": {"candidates": 128, "horizon": 5, "iterations": 3, "elites": 16}},
    }
    result = probe("kitchen2", "pot", seed=3, random_trajectories=12, updates=300, starts=STARTS,
                   actors=["random", "cem"], data_dir=tmp_path, preset="smoke", method="alan",
                   work_dir=tmp_path,
                   overrides=overrides)
    motion = {name: np.array([row["motion"] for row in result["outcomes"] if row["actor"] == name])
              for name in ("random", "cem")}
    assert all(len(values) == STARTS for values in motion.values()), {k: len(v) for k, v in motion.items()}
    differences = motion["cem"] - motion["random"]
    bound = _paired_lower_bound(differences)
    assert bound > 0.0, (f"planned mean {motion['cem'].mean():.4f} m vs random "
                         f"{motion['random'].mean():.4f} m; 95% lower bound of the gain {bound:.4f} m")
