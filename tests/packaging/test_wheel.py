"""The wheel: built from this checkout, installed into a fresh virtual environment, it serves the dashboard."""

from __future__ import annotations

import os
import shutil
import site
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import httpx
import pytest

from benchmarks.live import free_port

ROOT = Path(__file__).resolve().parents[2]
PACKAGED = ("pyproject.toml", "README.md", "core", "server", "storage", "benchmarks", "web")


def run(command: list[str], **options) -> str:
    done = subprocess.run(command, capture_output=True, text=True, timeout=300, **options)
    assert done.returncode == 0, f"{command} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done.stdout


@pytest.mark.slow
def test_the_installed_wheel_serves_the_dashboard(tmp_path):
    # Build this checkout's wheel from a copy of its sources (the build writes beside them), without fetching
    # anything (the build backend is already installed here).
    env = {name: value for name, value in os.environ.items() if name not in ("PYTHONPATH", "ALAN_DB_URL")}
    source = tmp_path / "source"
    source.mkdir()
    for name in PACKAGED:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, source / name)
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path / "dist"),
         str(source)], env=env)
    wheel = next((tmp_path / "dist").glob("alan_lab-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "web/index.html" in names and "web/js/api.js" in names
    # A fresh venv with the wheel installed without dependencies; then it is shown this interpreter's
    # (fastapi, torch, ...) through a .pth file, which does not run their .pth files (this checkout's
    # editable install among them), so it sees none of the checkout.
    venv = tmp_path / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    python = venv / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps", str(wheel)], env=env)
    venv_site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]).strip())
    (venv_site / "dependencies.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    env.update(ALAN_DATA=str(tmp_path / "data"), ALAN_TORCH_THREADS="1", ALAN_VISER="0")
    installed = run([str(python), "-c", "import server.web; print(server.web.WEB_ROOT)"], cwd=tmp_path, env=env)
    assert installed.strip() == str(venv_site / "web"), installed

    port = free_port()
    with open(tmp_path / "serve.log", "wb") as log:
        process = subprocess.Popen([str(venv / "bin" / "alan"), "serve", "--port", str(port), "--no-viser"],
                                   cwd=tmp_path, env=env, stdout=log, stderr=subprocess.STDOUT)
    try:
        url = f"http://127.0.0.1:{port}"
        deadline = time.monotonic() + 120
        while True:
            assert process.poll() is None, (tmp_path / "serve.log").read_text()
            try:
                if httpx.get(f"{url}/api/health", timeout=5).status_code == 200:
                    break
            except httpx.TransportError:
                pass
            assert time.monotonic() < deadline, (tmp_path / "serve.log").read_text()
            time.sleep(0.25)
        page = httpx.get(f"{url}/", timeout=30)
        assert page.status_code == 200 and "<html" in page.text.lower()
        script = httpx.get(f"{url}/js/api.js", timeout=30)
        assert script.status_code == 200 and "export async function operatorOf" in script.text  # the source tree's file
        assert "javascript" in script.headers["content-type"]
    finally:
        process.terminate()
        process.wait(timeout=60)
