"""``/api/health``: is the lab up, and what is it running."""

from __future__ import annotations

import sqlalchemy as sa
from fastapi import APIRouter, Request

from server.deps import LabDep
from server.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(lab: LabDep, request: Request) -> Health:
    with lab.engine.connect() as connection:
        connection.execute(sa.text("SELECT 1"))
    return Health(
        status="ok",
        version=request.app.version,
        database=lab.engine.dialect.name,
        workers=lab.settings.workers,
        live_jobs=lab.jobs.live_count(),
        viser=request.app.state.viser.status,
        viser_port=lab.settings.viser_port,
    )
