"""The FastAPI app factory and its lifespan: database upgrade, first operator, job manager, Viser view."""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from urllib.parse import unquote

from fastapi import FastAPI, Request
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from starlette.types import ASGIApp, Receive, Scope, Send

from server.api.errors import document_error_bodies, install_error_handler
from server.api.router import api_router
from server.auth import announce_first_token, ensure_first_operator
from server.job_kinds import register_builtin_kinds
from server.lab import Lab
from server.settings import Settings
from server.viser.view import ViserView
from server.web import mount_dashboard

log = logging.getLogger("alan.server")

MULTIPART_OVERHEAD = 64 * 1024


class RefuseDotSegments:
    """404 for a request path with a ``..`` segment (percent-encoded, doubly encoded or with backslashes
    included) before any route sees it, so that no endpoint has to defend against path traversal."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            path = unquote(scope["path"]).replace("\\", "/")
            if ".." in path.split("/"):
                await JSONResponse(status_code=404, content={"detail": "Not Found"})(scope, receive, send)
                return
        await self.app(scope, receive, send)


def create_app(settings: Settings | None = None) -> FastAPI:
    """A configured app; nothing is opened until the lifespan runs (``uvicorn`` or ``TestClient``)."""
    settings = settings or Settings.from_env()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        lab = Lab.open(settings)
        with lab.sessions() as session:
            token = ensure_first_operator(session, settings.token_path)
        if token is not None:
            announce_first_token(token, settings.token_path)
        register_builtin_kinds()
        interrupted = lab.jobs.start()
        if interrupted:
            log.warning("marked %d job(s) from a previous server as interrupted: %s", len(interrupted), interrupted)
        view = ViserView(settings, lab)
        view.start()
        app.state.lab, app.state.viser = lab, view
        try:
            yield
        finally:
            # Jobs first: they stop at a safe point and checkpoint while the view still reads the store.
            lab.jobs.shutdown(settings.shutdown_timeout_seconds)
            view.stop()
            lab.close()

    app = FastAPI(
        title="ALAN Lab",
        version="0.1.0",
        description="Autonomous exploration lab over simulated MuJoCo play kitchens: runs, trajectories, "
        "labels, goals, goal reaching, metrics and jobs. Mutating endpoints need `Authorization: Bearer <token>`.",
        lifespan=lifespan,
        # Any request body over the upload cap (plus room for the multipart framing) is refused with 413
        # while it arrives, before it is buffered; the goal upload then applies the exact cap to the file.
        max_body_size=settings.max_upload_bytes + MULTIPART_OVERHEAD,
        # FastAPI's OpenTelemetry hooks look up the global tracer, meter and logger providers on every request
        # (os.environ reads included: 3.5 % of the event loop under 50 labellers, docs/server.md) even where
        # none is configured. Off unless ALAN_TELEMETRY asks for them; then FastAPI's defaults apply.
        telemetry=None if settings.telemetry else {"tracing": False, "metrics": False, "logs": False},
    )
    app.add_middleware(RefuseDotSegments)
    if settings.cors_origins:
        app.add_middleware(
            CORSMiddleware,
            allow_origins=list(settings.cors_origins),
            allow_methods=["*"],
            allow_headers=["*"],
        )

    @app.exception_handler(Exception)
    async def unexpected_error(request: Request, error: Exception) -> JSONResponse:
        log.exception("unexpected error on %s %s", request.method, request.url.path)
        return JSONResponse(status_code=500, content={"detail": f"internal error: {type(error).__name__}"})

    install_error_handler(app)
    app.include_router(api_router, prefix="/api")
    document_error_bodies(app)
    mount_dashboard(app)
    return app
