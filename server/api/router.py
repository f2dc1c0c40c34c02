"""The ``/api`` router, assembled from the resource routers."""

from fastapi import APIRouter

from server.api.routes import goals, health, jobs, labels, metrics, operators, reach, runs, trajectories

api_router = APIRouter()
for module in (health, operators, runs, trajectories, labels, goals, reach, metrics, jobs):
    api_router.include_router(module.router)
