"""The reach protocol's configuration: the refinement budget relative to the run's planner."""

from __future__ import annotations


def test_the_reach_budget_overrides_the_runs_planner_sizes():
    from core.goals.reach import ReachConfig
    from core.planning.cem import CEMConfig

    run = CEMConfig(candidates=256, elites=24, iterations=3, horizon=8)
    assert ReachConfig().planner(run) == run
    lighter = ReachConfig(candidates=64, iterations=2).planner(run)
    assert (lighter.candidates, lighter.elites, lighter.iterations, lighter.horizon) == (64, 6, 2, 8)
    assert ReachConfig(candidates=4).planner(run).elites == 2
