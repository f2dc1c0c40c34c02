"""50 operators label at once (100 labels each) on a live lab while an exploration run writes trajectories."""

from __future__ import annotations

import threading
import time
from collections import Counter

import httpx
import numpy as np
import pytest

from benchmarks.live import LiveServer
from server.auth import add_operator, ensure_first_operator
from server.lab import Lab
from server.settings import Settings
from tests.server.conftest import add_run

pytestmark = pytest.mark.slow

CLIENTS = 50
LABELS_EACH = 100
TRAJECTORIES = 20
WAIT = 240


def prepare(data_dir) -> tuple[list[int], list[tuple[str, str]]]:
    """A lab with a finished run of ``TRAJECTORIES`` trajectories and ``CLIENTS`` labelling operators."""
    lab = Lab.open(Settings(data_dir=data_dir, viser_enabled=False))
    try:
        with lab.sessions() as session:
            ensure_first_operator(session, lab.settings.token_path)
            operators = [add_operator(session, f"labeller-{index:02d}") for index in range(CLIENTS)]
        _, ids = add_run(lab, successes=tuple(index % 3 == 0 for index in range(TRAJECTORIES)))
    finally:
        lab.close()
    return ids, [(operator.name, token) for operator, token in operators]


def label_plan(client: int, ids: list[int]) -> list[tuple[int, bool, str]]:
    """What one client sends, in order: (trajectory id, verdict, note)."""
    rng = np.random.default_rng(client)
    return [(ids[int(rng.integers(len(ids)))], bool(rng.integers(2)), f"client {client} label {n}") for n in range(LABELS_EACH)]


def test_fifty_labellers_at_once_while_a_run_explores(tmp_path):
    data_dir = tmp_path / "lab"
    ids, operators = prepare(data_dir)
    server = LiveServer(data_dir).start()
    try:
        body = {"kitchen": "kitchen1", "target": "cabinet", "method": "random", "preset": "smoke", "trajectories": 6}
        (run,) = server.client.post("/runs", json=body).json()
        server.wait_for(lambda: server.client.get(f"/runs/{run['id']}").json()["status"] == "running", WAIT,
                        "the exploration run to start")
        plans = [label_plan(client, ids) for client in range(CLIENTS)]
        errors: list[str] = []
        start = threading.Barrier(CLIENTS)

        def label(client: int) -> None:
            headers = {"Authorization": f"Bearer {operators[client][1]}"}
            with httpx.Client(base_url=f"{server.url}/api", headers=headers, timeout=120) as http:
                start.wait()
                for trajectory_id, success, note in plans[client]:
                    try:
                        response = http.put(f"/trajectories/{trajectory_id}/label", json={"success": success, "note": note})
                    except httpx.HTTPError as error:
                        errors.append(f"client {client}: {type(error).__name__}: {error}")
                        continue
                    if response.status_code != 200:
                        errors.append(f"client {client}: {response.status_code} {response.text[:200]}")

        threads = [threading.Thread(target=label, args=(client,)) for client in range(CLIENTS)]
        before = server.client.get(f"/runs/{run['id']}").json()["trajectory_count"]
        began = time.perf_counter()
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        elapsed = time.perf_counter() - began
        during = server.client.get(f"/runs/{run['id']}").json()
        print(f"{CLIENTS * LABELS_EACH} labels by {CLIENTS} clients in {elapsed:.1f} s "
              f"({CLIENTS * LABELS_EACH / elapsed:.0f} labels/s); the run stored trajectories {before} -> "
              f"{during['trajectory_count']} meanwhile")
        assert errors == [], errors[:10]

        expected: dict[tuple[int, str], tuple[bool, str]] = {}
        sent = Counter()
        for client, plan in enumerate(plans):
            for trajectory_id, success, note in plan:
                expected[(trajectory_id, operators[client][0])] = (success, note)
                sent[trajectory_id] += 1
        for trajectory_id in ids:
            history = server.client.get(f"/trajectories/{trajectory_id}/labels/history").json()
            assert len(history) == sent[trajectory_id], (trajectory_id, len(history), sent[trajectory_id])
            current = server.client.get(f"/trajectories/{trajectory_id}/labels").json()
            got = {(label["trajectory_id"], label["labeller"]): (label["success"], label["note"]) for label in current}
            assert got == {key: value for key, value in expected.items() if key[0] == trajectory_id}

        server.wait_for(lambda: server.client.get(f"/runs/{run['id']}").json()["status"] not in ("queued", "running"),
                        WAIT, "the exploration run to end")
        finished = server.client.get(f"/runs/{run['id']}").json()
        assert finished["status"] == "finished" and finished["trajectory_count"] == 6, finished
    finally:
        server.stop()
