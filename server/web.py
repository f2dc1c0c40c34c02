"""Serving the dashboard (``web/``: static HTML, CSS and JS, no build step) at ``/``."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

WEB_ROOT = Path(__file__).resolve().parent.parent / "web"


def mount_dashboard(app: FastAPI, root: Path = WEB_ROOT) -> bool:
    """Mount the dashboard after the API routes; False (API only) when the directory is absent."""
    if not (root / "index.html").is_file():
        return False
    app.mount("/", StaticFiles(directory=root, html=True), name="dashboard")
    return True
