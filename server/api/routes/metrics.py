"""``/api/metrics``: cumulative coincidental successes (per run, per method), the runs paired by seed, run curves,
the reach table."""

from __future__ import annotations

import math
from typing import Literal

from fastapi import APIRouter, Query

from server.api.params import PathId, QueryIds
from server.deps import ReadSessionDep
from server.schemas import (
    MethodCurve,
    MetricPoint,
    Paired,
    PairedComparison,
    ReachCell,
    ReachTable,
    RunCurve,
    Successes,
)
from server.services import metrics as service
from server.services.runs import get_run

router = APIRouter(prefix="/metrics", tags=["metrics"])


@router.get("/successes", response_model=Successes)
def successes(
    session: ReadSessionDep,
    run_id: QueryIds = [],  # noqa: B006 - FastAPI reads list defaults per request
    source: Literal["oracle", "human"] = "oracle",
) -> Successes:
    """Cumulative coincidental successes against trajectories, judged by the oracle or by the labels."""
    runs, methods = service.success_curves(session, run_id, source)
    return Successes(
        source=source, runs=[RunCurve(**curve) for curve in runs], methods=[MethodCurve(**curve) for curve in methods]
    )


@router.get("/paired", response_model=Paired)
def paired(
    session: ReadSessionDep,
    run_id: QueryIds = [],  # noqa: B006 - FastAPI reads list defaults per request
    source: Literal["oracle", "human"] = "oracle",
) -> Paired:
    """Per object and pair of methods, the runs paired by seed: each seed's successes among the explored
    trajectories both reached, the mean difference and the exact one-sided sign-flip p-value each way."""
    return Paired(source=source, comparisons=[PairedComparison(**item)
                                              for item in service.paired_comparisons(session, run_id, source)])


@router.get("/runs/{run_id}", response_model=list[MetricPoint])
def run_metrics(
    run_id: PathId, session: ReadSessionDep, prefix: str | None = Query(default=None, max_length=64)
) -> list[MetricPoint]:
    """The run's training and exploration curves (``loss/...``, ``explore/...``), by name then step."""
    get_run(session, run_id)
    return [
        MetricPoint(name=name, step=step, value=value if math.isfinite(value) else None)
        for name, step, value in service.run_metrics(session, run_id, prefix)
    ]


@router.get("/reach", response_model=ReachTable)
def reach_table(session: ReadSessionDep, source: Literal["oracle", "human"] = "oracle") -> ReachTable:
    """The goal-reaching table: success rate per method and object."""
    return ReachTable(source=source, cells=[ReachCell(**cell) for cell in service.reach_table(session, source)])
