"""API latency: labelling trajectories with many concurrent clients against a live ``alan serve`` on loopback."""

from __future__ import annotations

import http.client
import json
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from benchmarks.live import LiveServer


@dataclass(frozen=True)
class ApiBench:
    """``clients`` threads, each on its own keep-alive connection, each sending ``requests_per_client``
    ``PUT /api/trajectories/{id}/label`` calls over ``trajectories`` stored trajectories."""

    clients: int = 50
    requests_per_client: int = 20
    trajectories: int = 100
    startup_timeout_s: float = 120.0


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
    with LiveServer(work_dir, startup_timeout=bench.startup_timeout_s) as server:
        port, token = server.port, server.token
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
        server_rss = server.peak_rss_mb()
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
