"""``alan operator`` and ``alan serve``: tokens made on the command line work, and the lab comes up and down."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.cli import main

ROOT = Path(__file__).resolve().parents[2]


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def test_operator_add_prints_a_token_that_authenticates(cli_settings, capsys):
    settings = cli_settings
    assert main(["operator", "add", "alice"]) == 0
    added = capsys.readouterr()
    token = added.out.strip()
    assert len(token) >= 40 and token not in added.err
    assert main(["operator", "add", "alice"]) == 1
    assert "already exists" in capsys.readouterr().err
    with TestClient(create_app(settings)) as client:
        me = client.get("/api/operators/me", headers={"Authorization": f"Bearer {token}"})
        assert me.status_code == 200 and me.json()["name"] == "alice"
    assert not settings.token_path.exists(), "the first-start token is only made when there is no operator yet"
    assert main(["operator", "list"]) == 0
    listed = capsys.readouterr().out
    assert "alice" in listed and token not in listed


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
        assert urllib.request.urlopen(f"http://127.0.0.1:{viser_port}/", timeout=30).status == 200
        assert urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30).status == 200
    finally:
        process.send_signal(signal.SIGINT)
        output, _ = process.communicate(timeout=120)
    assert process.returncode == 0, output
    assert token not in output.split("first operator token", 1)[-1].split("\n", 2)[-1], "the token is printed once"


def test_explore_compile_without_a_compiler_fails_before_making_a_run(cli_settings, capsys, monkeypatch):
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["explore", "--preset", "smoke", "--compile"]) == 2
    assert "C++ compiler" in capsys.readouterr().err
    data = cli_settings.data_dir
    assert not (data / "runs").exists() and not (data / "alan.db").exists()
