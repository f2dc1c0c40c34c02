"""``alan serve``: the lab comes up and down."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest

from benchmarks.live import free_port
from server.cli.serve import plain_http_warning

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.slow
def test_serve_brings_the_lab_up_and_down(tmp_path):
    port, viser_port = free_port(), free_port()
    env = {**os.environ, "ALAN_DATA": str(tmp_path), "ALAN_TORCH_THREADS": "1", "MUJOCO_GL": "egl"}
    process = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--port", str(port), "--viser-port", str(viser_port)],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        health = None
        for line in process.stdout:
            if "Uvicorn running on" in line:
                health = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=30))
                break
        assert health is not None and health["status"] == "ok", "the server did not start"
        token = (tmp_path / "operator-token").read_text().strip()
        assert oct((tmp_path / "operator-token").stat().st_mode & 0o777) == "0o600"
        request = urllib.request.Request(
            f"http://127.0.0.1:{port}/api/operators/me", headers={"Authorization": f"Bearer {token}"}
        )
        assert json.load(urllib.request.urlopen(request, timeout=30))["name"] == "operator"
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"http://127.0.0.1:{port}/api/jobs/events", timeout=30)
        assert refused.value.code == 401
        refused.value.close()  # the error holds the response's socket
        assert urllib.request.urlopen(f"http://127.0.0.1:{viser_port}/", timeout=30).status == 200
        assert urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30).status == 200
    finally:
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=120)
    assert process.returncode == 0, output
    assert token not in output.split("first operator token", 1)[-1].split("\n", 2)[-1], "the token is printed once"


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.1.1", "::1", "localhost"])
def test_loopback_serves_without_a_warning(host):
    assert plain_http_warning(host) is None


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.20", "::", "lab.example.org"])
def test_serving_beyond_loopback_warns_and_says_how_to_proxy(host):
    warning = plain_http_warning(host)
    assert warning is not None and host in warning and "TLS" in warning and "reverse proxy" in warning
    assert "docs/server.md" in warning


@pytest.mark.slow
def test_serve_on_all_interfaces_warns_at_start(tmp_path):
    port = free_port()
    env = {**os.environ, "ALAN_DATA": str(tmp_path), "ALAN_TORCH_THREADS": "1", "MUJOCO_GL": "egl"}
    process = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "serve", "--host", "0.0.0.0", "--port", str(port), "--no-viser"],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        before_running = []
        for line in process.stdout:
            if "Uvicorn running on" in line:
                break
            before_running.append(line)
        assert "WARNING: serving plain HTTP on 0.0.0.0" in "".join(before_running)
    finally:
        process.send_signal(signal.SIGINT)
        process.communicate(timeout=120)
