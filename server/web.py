"""Serving the dashboard (``web/``: static HTML, CSS and JS, no build step) at ``/``."""

from __future__ import annotations

from pathlib import Path

import plotly
from fastapi import FastAPI
from fastapi.responses import FileResponse
from fastapi.staticfiles import StaticFiles

WEB_ROOT = Path(__file__).resolve().parent.parent / "web"
"""The repository's ``web/`` in a checkout; the ``web`` package the wheel installs next to ``server`` otherwise."""
PLOTLY_JS = Path(plotly.__file__).resolve().parent / "package_data" / "plotly.min.js"
"""The charts' plotly.js comes from the installed plotly package (MIT), so the pages need no CDN."""


def mount_dashboard(app: FastAPI, root: Path = WEB_ROOT) -> bool:
    """Mount the dashboard after the API routes; False (API only) when the directory is absent."""
    if not (root / "index.html").is_file():
        return False

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> FileResponse:
        return FileResponse(PLOTLY_JS, media_type="text/javascript")

    app.mount("/", StaticFiles(directory=root, html=True), name="dashboard")
    return True
