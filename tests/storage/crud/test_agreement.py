"""Agreement of human labels with the oracle and between labellers, and cumulative-success curves."""

from __future__ import annotations

import pytest

from storage import crud
from tests.storage.factories import make_trajectory


@pytest.fixture
def trajectories(store, run, rng):
    # Oracle verdicts by index: success, success, failure, failure, success (unlabelled).
    return [
        store.append(run.id, index, make_trajectory(rng, success=success))
        for index, success in enumerate([True, True, False, False, True])
    ]


def test_agreement_stats(session, run, trajectories):
    t = trajectories
    crud.set_label(session, t[0], "ada", True)
    crud.set_label(session, t[0], "bob", True)
    crud.set_label(session, t[1], "ada", False)  # disagrees with the oracle
    crud.set_label(session, t[2], "ada", True)
    crud.set_label(session, t[2], "bob", False)  # a tie: counts as success, disagrees with the oracle
    crud.set_label(session, t[3], "ada", False)
    stats = crud.agreement_stats(session, run.id)
    assert (stats.trajectories, stats.labelled, stats.oracle_success) == (5, 4, 3)
    assert (stats.human_success, stats.both_success, stats.agree) == (2, 1, 2)
    assert stats.agreement == pytest.approx(0.5)
    # Human yes 2/4, oracle yes 2/4 among labelled: expected agreement 0.5, so kappa is 0.
    assert stats.kappa == pytest.approx(0.0)
    assert (stats.labeller_pairs, stats.labeller_agreement) == (2, pytest.approx(0.5))
    assert crud.human_verdicts(session, run.id) == {t[0]: True, t[1]: False, t[2]: True, t[3]: False}


def test_perfect_agreement_and_empty(session, run, trajectories):
    empty = crud.agreement_stats(session, run.id)
    assert (empty.labelled, empty.agreement, empty.kappa, empty.labeller_agreement) == (0, None, None, None)
    for trajectory_id, success in zip(trajectories[:4], [True, True, False, False], strict=True):
        crud.set_label(session, trajectory_id, "ada", success)
    stats = crud.agreement_stats(session, run.id)
    assert stats.agreement == 1.0 and stats.kappa == pytest.approx(1.0)


def test_success_curves(session, run, trajectories):
    assert crud.success_curve(session, run.id) == [1, 2, 2, 2, 3]
    crud.set_label(session, trajectories[2], "ada", True)
    crud.set_label(session, trajectories[0], "ada", False)
    assert crud.success_curve(session, run.id, source="human") == [0, 0, 1, 1, 1]
