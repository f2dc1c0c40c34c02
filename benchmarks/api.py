"""API latency: label writes from many operators against a live ``alan serve`` on loopback, closed and open loop.

The load clients are threads of the bench process, a different process from the server (as a real client
is); each client is its own operator with its own token and keep-alive connection, so that what the server
stored can be checked afterwards: every label kept in the history, and the current label of each
(trajectory, labeller) the last one that labeller sent.
"""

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
    """``clients`` operators. Closed loop: each sends ``requests_per_client`` ``PUT /api/trajectories/{id}/label``
    back to back over ``trajectories`` stored trajectories. Open loop: each sends ``open_rate_per_client``
    labels a second on a fixed schedule for ``open_seconds``, without and then with an exploration job
    (``open_job_preset``, method ``alan``) writing trajectories in the server beside them. The job is asked
    for ``open_job_trajectories`` so that it is still writing when the measurement ends (it is stopped then);
    a job that finished early would leave the "with a job" figures measured without one, which fails."""

    clients: int = 50
    requests_per_client: int = 20
    trajectories: int = 100
    open_rate_per_client: float = 2.0
    open_seconds: float = 15.0
    open_job_preset: str | None = "small"
    open_job_trajectories: int = 10_000
    job_start_timeout_s: float = 300.0
    startup_timeout_s: float = 120.0
    repeats: int = 3  # the whole sequence, each on a fresh server and database; the figures are their medians


# Figures a goal is set on (docs/benchmarks.md), and which way is worse: their worst repeat is reported beside
# the median, so that a tail that crosses a goal in one repeat shows.
WORST = {"api_label_open_p50_ms": max, "api_label_open_p99_ms": max, "api_label_open_idle_p50_ms": max,
         "api_label_open_idle_p99_ms": max, "api_label_requests_per_s": min}


@dataclass
class _Client:
    """One operator's connection and what it sent and saw."""

    token: str
    name: str
    latencies: list[float]
    errors: list[str]
    sent: dict[int, tuple[bool, str]]
    count: int = 0


def _fill_store(url: str, count: int) -> list[int]:
    """A run with ``count`` small trajectories in the fresh database ``url``; their ids."""
    from benchmarks.storage import trajectory_from
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    engine = make_engine(url)
    upgrade(engine)
    with session_factory(engine)() as session:
        run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="bench").id
    rng = np.random.default_rng(0)
    frames = rng.integers(0, 256, (5, 32, 32, 3), dtype=np.uint8)
    store = TrajectoryStore(engine)
    ids = [store.append(run_id, index, trajectory_from(frames, rng)) for index in range(count)]
    engine.dispose()
    return ids


def _add_operators(url: str, count: int, prefix: str) -> list[tuple[str, str]]:
    """``count`` new operators (name, token), written straight into the lab's database while it serves."""
    from storage import crud
    from storage.db import make_engine, session_factory

    engine = make_engine(url)
    with session_factory(engine)() as session:
        made = [crud.create_operator(session, f"{prefix}{number:03d}") for number in range(count)]
    engine.dispose()
    return [(operator.name, token) for operator, token in made]


def _label(connection: http.client.HTTPConnection, client: _Client, trajectory_id: int) -> None:
    """One label write: the verdict alternates and the note numbers it, so the last one sent is known."""
    success = client.count % 2 == 0
    note = f"{client.name}#{client.count}"
    client.count += 1
    connection.request("PUT", f"/api/trajectories/{trajectory_id}/label",
                       body=json.dumps({"success": success, "note": note}),
                       headers={"Authorization": f"Bearer {client.token}", "Content-Type": "application/json"})
    response = connection.getresponse()
    payload = response.read()
    if response.status != 200:
        client.errors.append(f"{response.status}: {payload[:200]!r}")
    else:
        client.sent[trajectory_id] = (success, note)


def _closed(port: int, client: _Client, ids: list[int], start: threading.Barrier) -> None:
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    start.wait()
    try:
        for trajectory_id in ids:
            began = time.perf_counter()
            _label(connection, client, trajectory_id)
            client.latencies.append(time.perf_counter() - began)
    finally:
        connection.close()


def _open(port: int, client: _Client, ids: list[int], schedule: list[float], start: threading.Barrier,
          origin: list[float]) -> None:
    """Send on ``schedule`` (seconds after the common origin); the latency counts from the scheduled time,
    so a server that falls behind is charged for the queue it causes (no coordinated omission)."""
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=60)
    start.wait()
    try:
        for trajectory_id, offset in zip(ids, schedule, strict=True):
            due = origin[0] + offset
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            _label(connection, client, trajectory_id)
            client.latencies.append(time.perf_counter() - due)
    finally:
        connection.close()


def _run_clients(targets: list[threading.Thread], start: threading.Barrier, origin: list[float]) -> float:
    for thread in targets:
        thread.start()
    origin.append(time.perf_counter() + 0.05)
    start.wait()
    began = time.perf_counter()
    for thread in targets:
        thread.join()
    return time.perf_counter() - began


def _verify(url: str, clients: list[_Client]) -> None:
    """Every label a client saw answered 200 is in the history, and each (trajectory, labeller)'s current
    label is the last one that labeller sent."""
    import sqlalchemy as sa

    from storage.db import make_engine, session_factory
    from storage.models import Label, LabelRevision

    engine = make_engine(url)
    names = [client.name for client in clients]
    with session_factory(engine, read_only=True)() as session:
        current = {(label.trajectory_id, label.labeller): (label.success, label.note)
                   for label in session.scalars(sa.select(Label).where(Label.labeller.in_(names)))}
        revisions = session.scalar(
            sa.select(sa.func.count()).select_from(LabelRevision).where(LabelRevision.labeller.in_(names)))
    engine.dispose()
    expected = {(trajectory_id, client.name): verdict for client in clients for trajectory_id, verdict in client.sent.items()}
    wrong = [key for key, verdict in expected.items() if current.get(key) != verdict]
    assert not wrong and len(current) == len(expected), (
        f"{len(wrong)} current labels differ from the last one sent, e.g. {wrong[:3]}; "
        f"{len(current)} stored for {len(expected)} pairs")
    sent = sum(client.count for client in clients)
    assert revisions == sent, f"{revisions} label revisions stored for {sent} labels sent"


def _figures(clients: list[_Client], prefix: str) -> dict[str, float]:
    errors = [error for client in clients for error in client.errors]
    assert not errors, f"{len(errors)} label requests failed, first: {errors[0]}"
    milliseconds = 1000.0 * np.asarray([latency for client in clients for latency in client.latencies])
    return {f"{prefix}_p50_ms": float(np.percentile(milliseconds, 50)),
            f"{prefix}_p99_ms": float(np.percentile(milliseconds, 99))}


def _closed_loop(bench: ApiBench, server: LiveServer, ids: list[int], operators: list[tuple[str, str]]) -> dict[str, float]:
    rng = np.random.default_rng(1)
    clients = [_Client(token, name, [], [], {}) for name, token in operators]
    plans = [[int(ids[i]) for i in rng.integers(len(ids), size=bench.requests_per_client)] for _ in clients]
    start = threading.Barrier(len(clients) + 1)
    threads = [threading.Thread(target=_closed, args=(server.port, client, plan, start))
               for client, plan in zip(clients, plans, strict=True)]
    cpu = server.cpu_seconds()
    elapsed = _run_clients(threads, start, [])
    cpu = server.cpu_seconds() - cpu
    _verify(server.database_url, clients)
    expected = bench.clients * bench.requests_per_client
    assert sum(len(client.latencies) for client in clients) == expected
    return {**_figures(clients, "api_label"), "api_label_requests_per_s": expected / elapsed,
            "api_label_server_cpu_ms": 1000.0 * cpu / expected,
            "api_clients": float(bench.clients), "api_requests": float(expected)}


def _open_loop(bench: ApiBench, server: LiveServer, ids: list[int], operators: list[tuple[str, str]],
               prefix: str, seed: int) -> dict[str, float]:
    rng = np.random.default_rng(seed)
    period = 1.0 / bench.open_rate_per_client
    count = max(1, int(bench.open_seconds * bench.open_rate_per_client))
    clients = [_Client(token, name, [], [], {}) for name, token in operators]
    # Each labeller keeps its own steady pace, the phases spread over one period.
    schedules = [[float(rng.uniform(0, period)) + number * period for number in range(count)] for _ in clients]
    plans = [[int(ids[i]) for i in rng.integers(len(ids), size=count)] for _ in clients]
    start = threading.Barrier(len(clients) + 1)
    origin: list[float] = []
    threads = [threading.Thread(target=_open, args=(server.port, client, plan, schedule, start, origin))
               for client, plan, schedule in zip(clients, plans, schedules, strict=True)]
    elapsed = _run_clients(threads, start, origin)
    _verify(server.database_url, clients)
    return {**_figures(clients, prefix), f"{prefix}_offered_per_s": len(clients) * count / elapsed}


def _start_job(server: LiveServer, preset: str, trajectories: int, timeout: float) -> int:
    """Start an exploration run and wait until it has stored a trajectory (its job writes beside the clients)."""
    run = server.api("POST", "/runs", {"kitchen": "kitchen1", "target": "cabinet", "method": "alan",
                                       "preset": preset, "seed": 0, "trajectories": trajectories})[0]

    def writing() -> bool:
        detail = server.api("GET", f"/runs/{run['id']}")
        assert detail["status"] not in ("failed", "stopped", "interrupted"), detail
        return detail["status"] == "running" and server.api("GET", f"/trajectories?run_id={run['id']}&limit=1")["total"] > 0

    server.wait_for(writing, timeout, "the exploration job's first trajectory", every=1.0)
    return int(run["id"])


def measure_api_labels(bench: ApiBench, work_dir: Path, db_url: str | None = None) -> dict[str, float]:
    """Closed-loop latency percentiles and throughput of label writes under ``bench.clients`` concurrent
    operators, open-loop percentiles at the offered rate without and with an exploration job, and the server
    process's peak RSS. Every request must succeed (200) and every label be stored as sent. The server's
    database: SQLite in ``work_dir``, or a scratch database on the PostgreSQL server that ``db_url`` names.

    The sequence runs ``bench.repeats`` times, each on a fresh server and database; each figure is the median
    over the repeats (the peak RSS their maximum), and each goal's figure (``WORST``) also comes as
    ``<name>_worst``, the worst repeat's."""
    from benchmarks.postgres import bench_database

    assert bench.repeats >= 1, bench.repeats
    runs = []
    for repeat in range(bench.repeats):
        directory = work_dir / f"repeat-{repeat}"
        directory.mkdir(parents=True, exist_ok=True)
        with bench_database(directory, db_url) as url:
            runs.append(_measure_api_labels(bench, directory, url))
    return summarize(runs)


def summarize(runs: list[dict[str, float]]) -> dict[str, float]:
    """The median of each figure over ``runs`` (the peak RSS: the maximum), each goal figure's worst run as
    ``<name>_worst``, and ``api_repeats``."""
    figures = {name: float(np.median([run[name] for run in runs])) for name in runs[0]}
    if "api_server_peak_rss_mb" in figures:
        figures["api_server_peak_rss_mb"] = max(run["api_server_peak_rss_mb"] for run in runs)
    for name, worse in WORST.items():
        if name in figures:
            figures[f"{name}_worst"] = float(worse(run[name] for run in runs))
    figures["api_repeats"] = float(len(runs))
    return figures


def _measure_api_labels(bench: ApiBench, work_dir: Path, url: str) -> dict[str, float]:
    ids = _fill_store(url, bench.trajectories)
    figures: dict[str, float] = {}
    with LiveServer(work_dir, startup_timeout=bench.startup_timeout_s, db_url=url) as server:
        warm = _Client(server.token, "operator", [], [], {})
        _closed(server.port, warm, ids[:5], threading.Barrier(1))
        figures.update(_closed_loop(bench, server, ids, _add_operators(url, bench.clients, "closed")))
        if bench.open_seconds > 0:
            figures.update(_open_loop(bench, server, ids, _add_operators(url, bench.clients, "idle"),
                                      "api_label_open_idle", seed=2))
            if bench.open_job_preset is not None:
                run_id = _start_job(server, bench.open_job_preset, bench.open_job_trajectories,
                                    bench.job_start_timeout_s)
                figures.update(_open_loop(bench, server, ids, _add_operators(url, bench.clients, "busy"),
                                          "api_label_open", seed=3))
                status = server.api("GET", f"/runs/{run_id}")["status"]
                assert status == "running", f"the exploration job was {status!r}, not running, when the measurement ended"
                assert server.client is not None
                stopped = server.client.post(f"/runs/{run_id}/stop")
                assert stopped.status_code == 202, stopped.text
        figures["api_server_peak_rss_mb"] = server.peak_rss_mb()
    return figures
