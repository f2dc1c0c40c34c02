"""The reproduction's report from the store: operators' labels become the human figure and the agreement."""

from __future__ import annotations

import csv

import numpy as np

from core.reproduce import Manifest, ReproduceConfig, write_report
from core.reproduce.plan import RunEntry
from server.services.reproduce import _records
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore
from tests.storage.factories import make_trajectory


def test_labels_in_the_store_reach_the_human_figure_and_agree_with_the_agreement_api(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine)
    store, sessions, rng = TrajectoryStore(engine), session_factory(engine), np.random.default_rng(0)
    config = ReproduceConfig(preset="smoke", targets=("cabinet",), methods=("alan", "random"), seeds=1, reach=False)
    manifest = Manifest.open(tmp_path / "out", config)
    oracle = {"alan": [False, True, True, False, True], "random": [False, False, True, False, False]}
    ids: dict[str, list[int]] = {}
    for method, verdicts in oracle.items():
        with sessions() as session:
            run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method=method, preset="smoke").id
        ids[method] = [store.append(run_id, index, make_trajectory(rng, success=success,
                                                                   phase="random" if index == 0 else "explore"))
                       for index, success in enumerate(verdicts)]
        manifest.runs[f"cabinet/{method}/seed0"] = RunEntry(run_id=run_id, explored=True)
    with sessions() as session:
        # ALAN: two labellers on index 1 (a tie: success, agrees), 2 disagrees, 3 agrees, 4 unlabelled; random: 3 agrees.
        crud.set_label(session, ids["alan"][1], "ada", True)
        crud.set_label(session, ids["alan"][1], "bob", False)
        crud.set_label(session, ids["alan"][2], "ada", False)
        crud.set_label(session, ids["alan"][3], "ada", False)
        crud.set_label(session, ids["random"][3], "ada", False)
        crud.set_label(session, ids["random"][0], "ada", True)  # the random phase: agreement only, not the figure

    records, trials = _records(engine, config, manifest)
    assert [record.human_success for record in records if record.method == "alan"] == [None, True, False, False, None]
    paths = write_report(tmp_path / "out", records, trials)

    curves: dict[str, list[float]] = {}
    with open(paths["human_curves"]) as handle:
        for row in csv.DictReader(handle):
            curves.setdefault(row["method"], []).append(float(row["mean"]))
    assert curves == {"random": [0.0], "alan": [1.0, 1.0, 1.0]}
    with open(paths["agreement_csv"]) as handle:
        (cabinet, everything) = list(csv.DictReader(handle))
    with session_factory(engine, read_only=True)() as session:
        stats = [crud.agreement_stats(session, manifest.runs[f"cabinet/{m}/seed0"].run_id) for m in oracle]
    assert int(everything["labelled"]) == sum(s.labelled for s in stats) == 5
    assert int(everything["agree"]) == sum(s.agree for s in stats) == 3
    assert cabinet["target"] == "cabinet" and cabinet["kind"] == "exploration"
    assert int(cabinet["human_success"]) == sum(s.human_success for s in stats)
    engine.dispose()


def test_a_runs_wall_clock_is_saved_as_it_goes_so_a_killed_session_loses_little(monkeypatch):
    from core.reproduce.plan import RunEntry
    from server.services import reproduce

    now = [100.0]
    monkeypatch.setattr(reproduce.time, "perf_counter", lambda: now[0])
    entry, saved = RunEntry(run_id=1, wall_s=50.0), []
    clock = reproduce._WallClock(entry, lambda: saved.append(entry.wall_s), every=30.0)
    now[0] = 110.0
    clock.tick()
    assert entry.wall_s == 60.0 and saved == [], "added at once, saved at most every 30 s"
    now[0] = 131.0
    clock.tick()
    assert entry.wall_s == 81.0 and saved == [81.0]
    now[0] = 135.0
    clock.tick(force=True)
    assert entry.wall_s == 85.0 and saved == [81.0, 85.0]


def test_the_wall_clock_serialises_ticks_from_several_threads(tmp_path):
    import threading
    import time

    from core.reproduce.plan import RunEntry
    from server.services import reproduce

    entry, writes = RunEntry(run_id=1), []
    inside = threading.Lock()

    def save():
        assert inside.acquire(blocking=False), "two manifest writes at once"
        time.sleep(0.001)  # as long as a write: another thread gets its turn meanwhile
        writes.append(entry.wall_s)
        inside.release()

    clock = reproduce._WallClock(entry, save, every=0.0)
    failures = []

    def ticks():
        try:
            for _ in range(100):
                clock.tick()
        except AssertionError as error:
            failures.append(error)

    threads = [threading.Thread(target=ticks) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert failures == [] and len(writes) == 400 and writes == sorted(writes)
