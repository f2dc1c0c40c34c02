"""The science regression test: after training on random play, actions planned on the alan objective
move the target more than random actions do from the same start states.

It runs ``benchmarks/planner_probe.py`` at the ``paper`` preset (128² frames, CEM 512 × 10 × 4):
25 random trajectories at kitchen1's cabinet, 300 updates of the world model, the change ensemble and
AWR, then the lab's planner and uniform random actions each act from the same 8 fresh start states.
It asks for the planner's mean door opening to beat random's with a one-sided 95 % paired-bootstrap
bound above zero. On development seed 11 the planner opened the door 0.081 rad on average against
random's 0.013 (docs/science.md, wave 2, section 3), so a regression in the world model, the
objective or the planner that leaves planning no better than random fails it. With fixed seeds and
one torch thread the run is deterministic on a given machine.

It takes about ten minutes on two CPU cores, too long for ``make test``: ``make science`` runs it
(``pytest -m science``).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.planner_probe import probe

STARTS = 8


def paired_lower_bound(differences: np.ndarray, confidence: float = 0.95, draws: int = 10_000) -> float:
    """One-sided bootstrap lower bound of the mean of paired differences."""
    rng = np.random.default_rng(0)
    means = rng.choice(differences, size=(draws, len(differences)), replace=True).mean(axis=1)
    return float(np.quantile(means, 1.0 - confidence))


def test_paired_lower_bound_separates_a_gain_from_noise():
    assert paired_lower_bound(np.array([0.02, 0.04, 0.05, 0.03, 0.06, 0.01, 0.02, 0.04])) > 0.0
    assert paired_lower_bound(np.array([0.02, -0.04, 0.05, -0.03, 0.01, -0.02, 0.0, -0.01])) < 0.0


@pytest.mark.science
def test_alan_planning_opens_the_cabinet_more_than_random_actions(tmp_path):
    result = probe("kitchen1", "cabinet", seed=11, random_trajectories=25, updates=300, starts=STARTS,
                   actors=["random", "cem"], data_dir=tmp_path, preset="paper", method="alan", work_dir=tmp_path)
    motion = {name: np.array([row["motion"] for row in result["outcomes"] if row["actor"] == name])
              for name in ("random", "cem")}
    assert all(len(values) == STARTS for values in motion.values()), {k: len(v) for k, v in motion.items()}
    bound = paired_lower_bound(motion["cem"] - motion["random"])
    assert bound > 0.0, (f"planned mean {motion['cem'].mean():.4f} rad vs random {motion['random'].mean():.4f} rad; "
                         f"95% lower bound of the gain {bound:.4f} rad")
