"""Serving the dashboard (``web/``: static HTML, CSS and JS, no build step) at ``/``."""

from __future__ import annotations

import gzip
from functools import cache
from pathlib import Path

import plotly
from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, Response
from fastapi.staticfiles import StaticFiles

WEB_ROOT = Path(__file__).resolve().parent.parent / "web"
"""The repository's ``web/`` in a checkout; the ``web`` package the wheel installs next to ``server`` otherwise."""
PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
"""The charts' plotly.js comes from the installed plotly package (MIT), so the pages need no CDN."""


@cache
def gzipped(path: Path) -> bytes:
    """The file compressed once per process (plotly.min.js: about 4.8 MB, 1.4 MB gzipped)."""
    return gzip.compress(path.read_bytes(), compresslevel=9, mtime=0)


def accepts_gzip(request: Request) -> bool:
    return any(part.split(";")[0].strip() == "gzip" for part in request.headers.get("accept-encoding", "").split(","))


def mount_dashboard(app: FastAPI, root: Path = WEB_ROOT) -> bool:
    """Mount the dashboard after the API routes; False (API only) when the directory is absent."""
    if not (root / "index.html").is_file():
        return False

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js(request: Request) -> Response:
        headers = {"Vary": "Accept-Encoding", "Cache-Control": "public, max-age=86400"}
        if accepts_gzip(request):
            return Response(gzipped(PLOTLY_JS), media_type="text/javascript",
                            headers={**headers, "Content-Encoding": "gzip"})
        return FileResponse(PLOTLY_JS, media_type="text/javascript", headers=headers)

    @app.get("/favicon.ico", include_in_schema=False)
    def favicon() -> FileResponse:
        return FileResponse(root / "favicon.svg", media_type="image/svg+xml")

    app.mount("/", StaticFiles(directory=root, html=True), name="dashboard")
    return True
