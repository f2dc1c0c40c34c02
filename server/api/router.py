"""The ``/api`` router, assembled from the resource routers."""

from fastapi import APIRouter

from server.api.routes import (
    catalog,
    exports,
    goals,
    health,
    jobs,
    labels,
    metrics,
    operators,
    reach,
    runs,
    trajectories,
)

api_router = APIRouter()
for module in (health, catalog, operators, runs, trajectories, labels, goals, reach, metrics, jobs, exports):
    api_router.include_router(module.router)
