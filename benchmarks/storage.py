"""Storage speed and size: appending a trajectory, serving one frame, listing 10,000 trajectories, bytes on disk,
writing labels; on SQLite or on a PostgreSQL server (``--db-url``).

``python -m benchmarks.storage [--db-url URL | --postgres] [--api] --json`` measures the store alone: on a SQLite
file, on the PostgreSQL server that ``URL`` names (a scratch database is made there and dropped), or on a
throwaway PostgreSQL server of its own (``--postgres``); ``--api`` adds the closed-loop label latency against a
live ``alan serve`` over the same database (benchmarks/api.py).
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import sqlalchemy as sa

from benchmarks.postgres import bench_database
from core.types import Trajectory
from storage import crud
from storage.crud import TrajectoryFilter
from storage.db import WalCheckpointer, make_engine, session_factory, upgrade
from storage.models import Label, LabelRevision
from storage.models import Trajectory as TrajectoryRow
from storage.store import TrajectoryStore

STEPS = 20
IMAGE_SIZE = 128
CHANGE_SIZE = 32


def kitchen_frames(steps: int = STEPS, image_size: int = IMAGE_SIZE, seed: int = 0) -> np.ndarray:
    """(steps+1, S, S, 3) frames of the real kitchen under random actions: what the store holds in practice."""
    from core.kitchen import AlanKitchenEnv

    env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=image_size, episode_length=steps)
    rng = np.random.default_rng(seed)
    observation, _ = env.reset(seed=seed)
    frames = [observation]
    for _ in range(steps):
        observation, *_ = env.step(rng.uniform(-1, 1, 7).astype(np.float32))
        frames.append(observation)
    env.close()
    return np.stack(frames)


def trajectory_from(frames: np.ndarray, rng: np.random.Generator) -> Trajectory:
    """A trajectory around ``frames`` with the lab's other arrays at their stored shapes."""
    steps = len(frames) - 1
    change = rng.random((steps + 1, CHANGE_SIZE, CHANGE_SIZE)) < 0.05
    change[0] = False
    return Trajectory(
        frames=frames,
        actions=rng.uniform(-1, 1, (steps, 7)).astype(np.float32),
        proprio=rng.normal(size=(steps + 1, 16)).astype(np.float32),
        change=change,
        change_sum=change.sum(axis=(1, 2)).astype(np.float32),
        object_state=rng.normal(size=(steps + 1, 8)).astype(np.float32),
        events={"success": False, "event": None},
        predicted_reward=rng.normal(size=steps).astype(np.float32),
    )


def _median_ms(
    function: Callable[[], object], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> float:
    times = []
    for _ in range(repeats):
        start = clock()
        function()
        times.append(clock() - start)
    return 1000.0 * statistics.median(times)


def measure_storage(
    tmp_dir: str | Path, frames: np.ndarray | None = None, list_count: int = 10_000, appends: int = 10,
    db_url: str | None = None, label_writers: int = 8, labels_per_writer: int = 40,
) -> dict[str, float]:
    """Figures of the store on a fresh database: a SQLite file under ``tmp_dir``, or a scratch database on the
    PostgreSQL server that ``db_url`` names.

    store_append_ms: median append of one trajectory (20 steps of 128^2 kitchen frames unless
    ``frames`` is given), store_append_cpu_ms: its CPU time; frame_read_ms: median ``frame_png``; sample_ms: median batch of 16 x 10
    steps (fewer for shorter frames) from the warm cache, sample_recent_ms: the same with a quarter of it from the
    10 newest trajectories (``core.explore.trainer.replay_batch``); list_10k_ms: median listing of
    ``list_count`` trajectories' metadata as summary rows (list_10k_objects_ms: as ORM objects);
    bytes_per_trajectory: growth of the database (SQLite: its file; PostgreSQL: ``pg_database_size``) per
    appended trajectory; label_write_ms, label_writes_per_s, label_group_writes_per_s: see ``measure_labels``.
    """
    with bench_database(Path(tmp_dir), db_url, "bench.db") as url:
        return _measure_storage(url, frames, list_count, appends, label_writers, labels_per_writer)


def _measure_storage(url: str, frames: np.ndarray | None, list_count: int, appends: int, label_writers: int,
                     labels_per_writer: int) -> dict[str, float]:
    frames = kitchen_frames() if frames is None else frames
    engine = make_engine(url)
    upgrade(engine)
    sessions = session_factory(engine)
    with sessions() as session:
        run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="bench")
        listed = crud.create_run(
            session, kitchen="kitchen1", target="cabinet", method="random", preset="bench"
        )
    store = TrajectoryStore(engine)
    rng = np.random.default_rng(0)

    def database_bytes() -> int:
        if engine.dialect.name == "postgresql":
            with engine.connect() as pg:
                return int(pg.exec_driver_sql("SELECT pg_database_size(current_database())").scalar_one())
        # A checkpoint runs outside any transaction: on the driver connection, which autocommits.
        connection = engine.raw_connection()
        try:
            assert connection.driver_connection is not None, "a pooled connection has its DBAPI connection"
            connection.driver_connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            connection.close()
        assert engine.url.database is not None, engine.url
        return Path(engine.url.database).stat().st_size

    empty = database_bytes()
    trajectory = trajectory_from(frames, rng)
    indices, ids = iter(range(2 * appends)), []
    append_ms = _median_ms(lambda: ids.append(store.append(run.id, next(indices), trajectory)), appends)
    # CPU time of this process alone: what an append costs when the machine is shared.
    append_cpu_ms = _median_ms(
        lambda: ids.append(store.append(run.id, next(indices), trajectory)), appends, time.process_time
    )
    bytes_per_trajectory = (database_bytes() - empty) / len(ids)

    reader = TrajectoryStore(engine, cache_bytes=0)
    picks = [(ids[int(rng.integers(len(ids)))], int(rng.integers(len(frames)))) for _ in range(100)]
    frame_iter = iter(picks)
    frame_ms = _median_ms(lambda: reader.frame_png(*next(frame_iter)), len(picks))

    window = min(10, len(frames) - 1)
    store.sample(run.id, 16, window, rng)
    sample_ms = _median_ms(lambda: store.sample(run.id, 16, window, rng), 10)
    # A quarter of the batch from the 10 newest (schedule.recent_fraction, docs/science.md §33): one more query.
    from core.explore.presets import ScheduleConfig
    from core.explore.trainer import replay_batch

    mixed = ScheduleConfig(batch_size=16, batch_length=window, recent_fraction=0.25, recent_trajectories=10)
    sample_recent_ms = _median_ms(lambda: replay_batch(store, run.id, mixed, rng), 10)

    with sessions() as session:
        rows = [
            {
                "run_id": listed.id,
                "index": index,
                "phase": "explore",
                "length": STEPS,
                "height": IMAGE_SIZE,
                "width": IMAGE_SIZE,
                "change_total": float(index % 97),
                "success": index % 13 == 0,
                "event": None,
                "events": {"success": index % 13 == 0},
                "info": {"interventions": 0},
            }
            for index in range(list_count)
        ]
        session.execute(sa.insert(TrajectoryRow), rows)
        session.commit()
    read_sessions = session_factory(engine, read_only=True)

    def list_all(listing: Callable[..., list]) -> None:
        with read_sessions() as session:
            found = listing(session, TrajectoryFilter(run_id=listed.id), limit=list_count)
            assert len(found) == list_count, len(found)

    list_ms = _median_ms(lambda: list_all(crud.list_trajectory_summaries), 3)
    list_objects_ms = _median_ms(lambda: list_all(crud.list_trajectories), 3)
    labels = measure_labels(engine, ids, writers=label_writers, per_writer=labels_per_writer)
    engine.dispose()
    return {
        **labels,
        "store_append_ms": append_ms,
        "store_append_cpu_ms": append_cpu_ms,
        "frame_read_ms": frame_ms,
        "sample_ms": sample_ms,
        "sample_recent_ms": sample_recent_ms,
        "list_10k_ms": list_ms,
        "list_10k_objects_ms": list_objects_ms,
        "bytes_per_trajectory": bytes_per_trajectory,
    }


def measure_labels(engine: sa.Engine, trajectory_ids: list[int], writers: int = 8, per_writer: int = 40,
                   group: int = 64) -> dict[str, float]:
    """Label writes straight into the store (no HTTP), each checked afterwards.

    label_write_ms: median ``crud.set_label``, one label per transaction, one writer; label_writes_per_s:
    ``writers`` threads each setting ``per_writer`` labels, one per transaction (on SQLite they queue on the
    writer lock, on PostgreSQL they run side by side); label_group_writes_per_s: ``crud.set_labels`` of
    ``group`` labels per transaction from one thread, what the server's label writer commits.
    """
    sessions = session_factory(engine)
    picks = np.random.default_rng(1).integers(len(trajectory_ids), size=(writers, per_writer))
    counter = iter(range(10**9))

    def one() -> None:
        number = next(counter)
        with sessions() as session:
            crud.set_label(session, trajectory_ids[number % len(trajectory_ids)], "bench-single", number % 2 == 0)

    single_ms = _median_ms(one, per_writer)
    start, errors = threading.Barrier(writers + 1), []

    def writer(number: int) -> None:
        try:
            start.wait()
            for count, pick in enumerate(picks[number]):
                with sessions() as session:
                    crud.set_label(session, trajectory_ids[pick], f"bench-{number}", count % 2 == 0, f"#{count}")
        except Exception as error:  # reported below: a failed write fails the measurement
            errors.append(error)

    threads = [threading.Thread(target=writer, args=(number,)) for number in range(writers)]
    for thread in threads:
        thread.start()
    start.wait()
    began = time.perf_counter()
    for thread in threads:
        thread.join()
    concurrent_s = time.perf_counter() - began
    assert not errors, errors[:3]
    writes = [crud.LabelWrite(trajectory_ids[int(pick)], f"bench-group-{number % 16}", number % 3 == 0)
              for number, pick in enumerate(picks.reshape(-1))]
    began = time.perf_counter()
    for first in range(0, len(writes), group):
        with sessions() as session:
            crud.set_labels(session, writes[first:first + group])
    grouped_s = time.perf_counter() - began
    with sessions() as session:
        for number in range(writers):
            last = {trajectory_ids[pick]: count % 2 == 0 for count, pick in enumerate(picks[number])}
            stored = {label.trajectory_id: label.success for label in session.scalars(
                sa.select(Label).where(Label.labeller == f"bench-{number}"))}
            assert stored == last, f"writer {number}'s current labels are not the last it wrote"
        revisions = session.scalar(sa.select(sa.func.count()).select_from(LabelRevision).where(
            LabelRevision.labeller.like("bench-%")))
    assert revisions == per_writer + 2 * writers * per_writer, revisions
    return {
        "label_write_ms": single_ms,
        "label_writes_per_s": writers * per_writer / concurrent_s,
        "label_group_writes_per_s": len(writes) / grouped_s,
    }


def measure_commit_stalls(tmp_dir: str | Path, frames: np.ndarray | None = None, labels: int = 3000,
                          append_every: int = 50) -> dict[str, float]:
    """How often a label's commit stalls on SQLite, with SQLite's own WAL checkpoints (inside whichever commit
    takes the log past 1000 pages) and with the lab's (a ``WalCheckpointer`` thread, every 1 s).

    On a fresh file each time: ``labels`` one-label transactions (``crud.set_labels``, the server's label
    writer's path, one writer), with a trajectory appended every ``append_every`` labels as an exploration
    job beside the labellers does. label_commit_p50_ms, label_commit_p99_ms and label_commit_p999_ms with
    the lab's checkpoints, their ``_sqlite_checkpoints`` twins with SQLite's. SQLite only. A loaded machine
    moves all of them (a commit preempted by another process's time slice); compare the pairs.
    """
    frames = kitchen_frames() if frames is None else frames
    Path(tmp_dir).mkdir(parents=True, exist_ok=True)
    figures: dict[str, float] = {}
    for background, suffix in ((True, ""), (False, "_sqlite_checkpoints")):
        name = "commits_lab.db" if background else "commits_sqlite.db"
        engine = make_engine(f"sqlite:///{Path(tmp_dir) / name}", autocheckpoint=not background)
        upgrade(engine)
        checkpointer = WalCheckpointer(engine).start() if background else None
        try:
            sessions, store, rng = session_factory(engine), TrajectoryStore(engine), np.random.default_rng(0)
            with sessions() as session:
                run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="bench")
            trajectory = trajectory_from(frames, rng)
            ids = [store.append(run.id, index, trajectory) for index in range(4)]
            latencies = []
            for number in range(labels):
                if number % append_every == 0:
                    ids.append(store.append(run.id, len(ids), trajectory))
                write = crud.LabelWrite(ids[number % len(ids)], f"bench-{number % 50}", number % 2 == 0)
                began = time.perf_counter()
                with sessions() as session:
                    crud.set_labels(session, [write])
                latencies.append((time.perf_counter() - began) * 1000)
        finally:
            if checkpointer is not None:
                checkpointer.close()
            engine.dispose()
        for name, percentile in (("p50", 50), ("p99", 99), ("p999", 99.9)):
            figures[f"label_commit_{name}_ms{suffix}"] = float(np.percentile(latencies, percentile))
    return figures


def main(argv: list[str] | None = None) -> int:
    from benchmarks.postgres import throwaway_server

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--db-url", default=None, help="a PostgreSQL server's URL (its user needs CREATEDB)")
    where.add_argument("--postgres", action="store_true", help="on a throwaway PostgreSQL server of its own")
    parser.add_argument("--api", action="store_true", help="also the closed-loop label latency against alan serve")
    parser.add_argument("--list-count", type=int, default=10_000)
    parser.add_argument("--appends", type=int, default=10)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    def measure(db_url: str | None) -> dict[str, float]:
        from benchmarks.api import ApiBench, measure_api_labels

        with tempfile.TemporaryDirectory(prefix="alan-store-bench-") as scratch:
            figures = measure_storage(Path(scratch) / "store", list_count=args.list_count, appends=args.appends,
                                      db_url=db_url)
            if args.api:
                figures.update(measure_api_labels(ApiBench(open_seconds=0), Path(scratch) / "api", db_url=db_url))
        return figures

    if args.postgres:
        with throwaway_server() as server:
            figures = measure(server.url)
    else:
        figures = measure(args.db_url)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        for name, value in sorted(figures.items()):
            print(f"{name:40s} {value:12.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
