"""Agreement of each labeller with the oracle and between labellers (Cohen's kappa beside raw agreement)."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from itertools import combinations

import sqlalchemy as sa
from sqlalchemy.orm import Session

from storage.models import Label
from storage.models import Trajectory as TrajectoryRow


def cohen_kappa(first: Sequence[bool], second: Sequence[bool]) -> float | None:
    """Cohen's kappa of two binary raters; None when undefined (no items, or both constant and equal)."""
    assert len(first) == len(second), (len(first), len(second))
    count = len(first)
    if count == 0:
        return None
    observed = sum(a == b for a, b in zip(first, second, strict=True)) / count
    p_first, p_second = sum(first) / count, sum(second) / count
    expected = p_first * p_second + (1 - p_first) * (1 - p_second)
    if expected >= 1.0:
        return None
    return (observed - expected) / (1 - expected)


def agreement(session: Session, run_ids: Sequence[int] = ()) -> tuple[list[dict], list[dict]]:
    """Per labeller: counts and agreement with the oracle; per pair of labellers: agreement on the
    trajectories both labelled. Agreement is the fraction of equal verdicts, kappa corrects it for chance."""
    query = sa.select(Label.labeller, Label.trajectory_id, Label.success, TrajectoryRow.success).join(
        TrajectoryRow, TrajectoryRow.id == Label.trajectory_id
    )
    if run_ids:
        query = query.where(TrajectoryRow.run_id.in_(run_ids))
    verdicts: dict[str, dict[int, tuple[bool, bool]]] = defaultdict(dict)
    for labeller, trajectory_id, human_success, oracle_success in session.execute(query).all():
        verdicts[labeller][trajectory_id] = (bool(human_success), bool(oracle_success))
    labellers = []
    for labeller in sorted(verdicts):
        pairs = list(verdicts[labeller].values())
        human = [h for h, _ in pairs]
        oracle = [o for _, o in pairs]
        labellers.append(
            {
                "labeller": labeller,
                "labels": len(pairs),
                "successes": sum(human),
                "oracle_agreement": _fraction_equal(human, oracle),
                "oracle_kappa": cohen_kappa(human, oracle),
            }
        )
    pairs_out = []
    for first, second in combinations(sorted(verdicts), 2):
        common = sorted(set(verdicts[first]) & set(verdicts[second]))
        a = [verdicts[first][t][0] for t in common]
        b = [verdicts[second][t][0] for t in common]
        pairs_out.append(
            {
                "first": first,
                "second": second,
                "common": len(common),
                "agreement": _fraction_equal(a, b),
                "kappa": cohen_kappa(a, b),
            }
        )
    return labellers, pairs_out


def _fraction_equal(first: Sequence[bool], second: Sequence[bool]) -> float | None:
    if not first:
        return None
    return sum(a == b for a, b in zip(first, second, strict=True)) / len(first)
