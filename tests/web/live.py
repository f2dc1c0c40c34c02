"""A live ``alan serve`` in a subprocess on free ports with its own data directory, and a Chromium to drive it."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
]
SCREENSHOTS = Path(__file__).resolve().parents[2] / "docs" / "screenshots"


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@dataclass
class LiveLab:
    """A running lab: its URLs, operator token and data directory; ``api`` calls its HTTP API."""

    url: str
    viser_url: str
    token: str
    data_dir: Path
    process: subprocess.Popen

    def api(self, method: str, path: str, body: dict | None = None, data: bytes | None = None,
            content_type: str = "application/json") -> dict | list:
        payload = json.dumps(body).encode() if body is not None else data
        request = urllib.request.Request(f"{self.url}/api{path}", data=payload, method=method)
        request.add_header("Authorization", f"Bearer {self.token}")
        if payload is not None:
            request.add_header("Content-Type", content_type)
        with urllib.request.urlopen(request, timeout=30) as response:
            return json.loads(response.read() or b"null")

    def wait_for(self, predicate, timeout: float, what: str, every: float = 0.5):
        """Poll ``predicate`` until it returns something truthy; fail with ``what`` and the server's log."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            assert self.process.poll() is None, f"the lab exited while waiting for {what}:\n{self.log()}"
            time.sleep(every)
        raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}\n{self.log()[-4000:]}")

    def log(self) -> str:
        return (self.data_dir / "serve.log").read_text(errors="replace")


@contextlib.contextmanager
def live_lab(data_dir: Path, viser: bool, startup_timeout: float = 120.0) -> Iterator[LiveLab]:
    """Start ``alan serve`` with ``ALAN_DATA=data_dir`` and stop it (SIGTERM, then SIGKILL) afterwards."""
    port, viser_port = free_port(), free_port()
    env = dict(os.environ, ALAN_DATA=str(data_dir), MUJOCO_GL="egl", PYOPENGL_PLATFORM="egl",
               ALAN_TORCH_THREADS="1", ALAN_VISER="1" if viser else "0", ALAN_WORKERS="1")
    data_dir.mkdir(parents=True, exist_ok=True)
    log = open(data_dir / "serve.log", "wb")  # noqa: SIM115 - closed below, after the process
    command = [sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--viser-port", str(viser_port)]
    process = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT,
                               cwd=Path(__file__).resolve().parents[2])
    lab = LiveLab(f"http://127.0.0.1:{port}", f"http://127.0.0.1:{viser_port}", "", data_dir, process)
    try:
        def healthy() -> bool:
            try:
                with urllib.request.urlopen(f"{lab.url}/api/health", timeout=5) as response:
                    return response.status == 200
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                return False

        lab.wait_for(healthy, startup_timeout, "/api/health")
        lab.token = (data_dir / "operator-token").read_text().strip()
        yield lab
    finally:
        process.terminate()
        try:
            process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        log.close()


@contextlib.contextmanager
def chromium() -> Iterator[object]:
    """Debian's Chromium under playwright with the flags of shared/DESIGN.md (WebGL in software)."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def save_screenshot(page_or_pixels, name: str) -> None:
    """With ``ALAN_SCREENSHOTS=1``, keep a screenshot (of a page, or pixels already taken) as
    docs/screenshots/<name>.png, which the README shows."""
    if os.environ.get("ALAN_SCREENSHOTS") != "1":
        return
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    if isinstance(page_or_pixels, np.ndarray):
        Image.fromarray(page_or_pixels).save(path)
    else:
        page_or_pixels.screenshot(path=str(path))
