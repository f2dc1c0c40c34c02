"""The ``/api`` router, assembled from the resource routers; everything but the health check, the catalog
(what the public OpenAPI document also lists) and signing out needs an operator (``server.deps.get_operator``)."""

from fastapi import APIRouter, Depends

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
    session,
    trajectories,
)
from server.deps import get_operator

api_router = APIRouter()
for public in (health, catalog):
    api_router.include_router(public.router)
# The session router's POST asks for the operator itself; its DELETE, which only clears a cookie, does not.
api_router.include_router(session.router)
for module in (operators, runs, trajectories, labels, goals, reach, metrics, jobs, exports):
    api_router.include_router(module.router, dependencies=[Depends(get_operator)])
