"""API latency: labelling trajectories with many concurrent clients against a live ``alan serve`` on loopback."""

from __future__ import annotations

import contextlib
import http.client
import json
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from server.settings import child_environment


@dataclass(frozen=True)
class ApiBench:
    """``clients`` threads, each on its own keep-alive connection, each sending ``requests_per_client``
    ``PUT /api/trajectories/{id}/label`` calls over ``trajectories`` stored trajectories."""

    clients: int = 50
    requests_per_client: int = 20
    trajectories: int = 100
    startup_timeout_s: float = 120.0


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def _fill_store(data_dir: Path, count: int) -> list[int]:
    """A run with ``count`` small trajectories in a fresh database under ``data_dir``; their ids."""
    from benchmarks.storage import trajectory_from
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="bench").id
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (5, 32, 32, 3), dtype=np.uint8)
    store = TrajectoryStore(engine)
    ids = [store.append(run_id, index, trajectory_from(frames, rng)) for index in range(count)]
    engine.dispose()
    return ids


def _peak_rss_mb(pid: int) -> float:
    """The process's high-water resident set (VmHWM) in MiB, read from /proc (Linux)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no VmHWM for process {pid}")


@contextlib.contextmanager
def live_server(data_dir: Path, timeout_s: float) -> Iterator[tuple[subprocess.Popen, int, str]]:
    """``alan serve --no-viser`` on a free loopback port with ``ALAN_DATA=data_dir``: (process, port, token).
    Stopped with SIGTERM (then SIGKILL) afterwards; its log is ``data_dir/serve.log``."""
    port = _free_port()
    env = child_environment(data_dir, ALAN_TORCH_THREADS="1", ALAN_VISER="0")
    command = [sys.executable, "-m", "server.cli", "serve", "--host", "127.0.0.1", "--port", str(port), "--no-viser",
               "--workers", "1"]
    with open(data_dir / "serve.log", "wb") as log:
        process = subprocess.Popen(command, env=env, stdout=log, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + timeout_s
            while True:
                if process.poll() is not None:
                    raise RuntimeError(f"alan serve exited ({process.returncode}):\n"
                                       f"{(data_dir / 'serve.log').read_text(errors='replace')[-3000:]}")
                try:
                    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/health", timeout=5) as response:
                        if response.status == 200:
                            break
                except OSError:
                    pass
                if time.monotonic() > deadline:
                    raise TimeoutError(f"alan serve did not answer /api/health within {timeout_s:.0f} s")
                time.sleep(0.3)
            token = (data_dir / "operator-token").read_text().strip()
            yield process, port, token
        finally:
            process.terminate()
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _client(port: int, token: str, ids: list[int], start: threading.Barrier, latencies: list[float],
            errors: list[str]) -> None:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    headers = {"Authorization": f"Bearer {token}", "Content-Type": "application/json"}
    start.wait()
    try:
        for number, trajectory_id in enumerate(ids):
            body = json.dumps({"success": number % 2 == 0, "note": "bench"})
            began = time.perf_counter()
            connection.request("PUT", f"/api/trajectories/{trajectory_id}/label", body=body, headers=headers)
            response = connection.getresponse()
            payload = response.read()
            latencies.append(time.perf_counter() - began)
            if response.status != 200:
                errors.append(f"{response.status}: {payload[:200]!r}")
    finally:
        connection.close()


def measure_api_labels(bench: ApiBench, work_dir: Path) -> dict[str, float]:
    """Latency percentiles of label writes under ``bench.clients`` concurrent clients, the throughput,
    and the server process's peak RSS. Every request must succeed (200)."""
    work_dir.mkdir(parents=True, exist_ok=True)
    ids = _fill_store(work_dir, bench.trajectories)
    rng = np.random.default_rng(1)
    plans = [[int(ids[i]) for i in rng.integers(len(ids), size=bench.requests_per_client)] for _ in range(bench.clients)]
    with live_server(work_dir, bench.startup_timeout_s) as (process, port, token):
        warm: list[float] = []
        _client(port, token, ids[:5], threading.Barrier(1), warm, [])
        latencies: list[float] = []
        errors: list[str] = []
        start = threading.Barrier(bench.clients + 1)
        threads = [threading.Thread(target=_client, args=(port, token, plan, start, latencies, errors))
                   for plan in plans]
        for thread in threads:
            thread.start()
        start.wait()
        began = time.perf_counter()
        for thread in threads:
            thread.join()
        elapsed = time.perf_counter() - began
        server_rss = _peak_rss_mb(process.pid)
    assert not errors, f"{len(errors)} label requests failed, first: {errors[0]}"
    expected = bench.clients * bench.requests_per_client
    assert len(latencies) == expected, (len(latencies), expected)
    milliseconds = 1000.0 * np.asarray(latencies)
    return {
        "api_label_p50_ms": float(np.percentile(milliseconds, 50)),
        "api_label_p99_ms": float(np.percentile(milliseconds, 99)),
        "api_label_requests_per_s": expected / elapsed,
        "api_clients": float(bench.clients),
        "api_requests": float(expected),
        "api_server_peak_rss_mb": server_rss,
    }
