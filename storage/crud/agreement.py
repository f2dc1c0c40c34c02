"""How human labels relate to the oracle and to each other, and cumulative-success curves."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from itertools import combinations
from typing import Literal

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.models import Label, Trajectory


@dataclass(frozen=True)
class AgreementStats:
    """Human verdicts against the oracle's on the labelled trajectories of a run (or of all runs).

    The human verdict of a trajectory is the majority of its current labels (a tie counts as success).
    ``kappa`` is Cohen's kappa between human and oracle, None when it is undefined (one class only).
    ``labeller_pairs`` counts pairs of labellers who labelled the same trajectory, ``labeller_agreement``
    the fraction of those pairs that agreed (None without pairs).
    """

    trajectories: int
    labelled: int
    human_success: int
    oracle_success: int
    both_success: int
    agree: int
    agreement: float | None
    kappa: float | None
    labeller_pairs: int
    labeller_agreement: float | None


def _labels_by_trajectory(session: Session, run_id: int | None) -> dict[int, list[bool]]:
    query = sa.select(Label.trajectory_id, Label.success).join(
        Trajectory, Label.trajectory_id == Trajectory.id
    )
    if run_id is not None:
        query = query.where(Trajectory.run_id == run_id)
    votes: dict[int, list[bool]] = defaultdict(list)
    for trajectory_id, success in session.execute(query.order_by(Label.trajectory_id, Label.labeller)):
        votes[trajectory_id].append(bool(success))
    return votes


def human_verdicts(session: Session, run_id: int | None = None) -> dict[int, bool]:
    """Trajectory id -> majority of its current labels (ties count as success), labelled ones only."""
    return {
        tid: 2 * sum(votes) >= len(votes) for tid, votes in _labels_by_trajectory(session, run_id).items()
    }


def agreement_stats(session: Session, run_id: int | None = None) -> AgreementStats:
    """Agreement of humans with the oracle, and between labellers, over a run (or all runs)."""
    query = sa.select(Trajectory.id, Trajectory.success)
    if run_id is not None:
        query = query.where(Trajectory.run_id == run_id)
    oracle = {tid: bool(success) for tid, success in session.execute(query)}
    votes = _labels_by_trajectory(session, run_id)
    human = {tid: 2 * sum(v) >= len(v) for tid, v in votes.items()}
    labelled = len(human)
    human_yes = sum(human.values())
    oracle_yes = sum(oracle[tid] for tid in human)
    both = sum(human[tid] and oracle[tid] for tid in human)
    agree = sum(human[tid] == oracle[tid] for tid in human)
    kappa = None
    if labelled:
        expected = (human_yes * oracle_yes + (labelled - human_yes) * (labelled - oracle_yes)) / labelled**2
        if expected < 1:
            kappa = (agree / labelled - expected) / (1 - expected)
    pairs = [(a, b) for v in votes.values() for a, b in combinations(v, 2)]
    return AgreementStats(
        trajectories=len(oracle),
        labelled=labelled,
        human_success=human_yes,
        oracle_success=sum(oracle.values()),
        both_success=both,
        agree=agree,
        agreement=agree / labelled if labelled else None,
        kappa=kappa,
        labeller_pairs=len(pairs),
        labeller_agreement=sum(a == b for a, b in pairs) / len(pairs) if pairs else None,
    )


def success_curve(session: Session, run_id: int, source: Literal["oracle", "human"] = "oracle") -> list[int]:
    """Cumulative number of successes after each trajectory of the run, in index order.

    With ``source="human"`` an unlabelled trajectory counts as no success.
    """
    rows = session.execute(
        sa.select(Trajectory.id, Trajectory.success)
        .where(Trajectory.run_id == run_id)
        .order_by(Trajectory.index)
    ).all()
    verdicts = human_verdicts(session, run_id) if source == "human" else {tid: bool(s) for tid, s in rows}
    curve, total = [], 0
    for trajectory_id, _ in rows:
        total += int(verdicts.get(trajectory_id, False))
        curve.append(total)
    return curve
