"""Storage speed and size: appending a trajectory, serving one frame, listing 10,000 trajectories, bytes on disk."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import sqlalchemy as sa

from core.types import Trajectory
from storage import crud
from storage.crud import TrajectoryFilter
from storage.db import make_engine, session_factory, upgrade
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
    tmp_dir: str | Path, frames: np.ndarray | None = None, list_count: int = 10_000, appends: int = 10
) -> dict[str, float]:
    """Figures of the store on a fresh SQLite database under ``tmp_dir``.

    store_append_ms: median append of one trajectory (20 steps of 128^2 kitchen frames unless
    ``frames`` is given), store_append_cpu_ms: its CPU time; frame_read_ms: median ``frame_png``; sample_ms: median batch of 16 x 10
    steps (fewer for shorter frames) from the warm cache; list_10k_ms: median listing of
    ``list_count`` trajectories' metadata as summary rows (list_10k_objects_ms: as ORM objects);
    bytes_per_trajectory: growth of the database file per appended trajectory.
    """
    tmp_dir = Path(tmp_dir)
    tmp_dir.mkdir(parents=True, exist_ok=True)
    path = tmp_dir / "bench.db"
    for leftover in tmp_dir.glob("bench.db*"):
        leftover.unlink()
    frames = kitchen_frames() if frames is None else frames
    engine = make_engine(f"sqlite:///{path}")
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
        # A checkpoint runs outside any transaction: on the driver connection, which autocommits.
        connection = engine.raw_connection()
        try:
            assert connection.driver_connection is not None, "a pooled connection has its DBAPI connection"
            connection.driver_connection.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        finally:
            connection.close()
        return path.stat().st_size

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
    engine.dispose()
    return {
        "store_append_ms": append_ms,
        "store_append_cpu_ms": append_cpu_ms,
        "frame_read_ms": frame_ms,
        "sample_ms": sample_ms,
        "list_10k_ms": list_ms,
        "list_10k_objects_ms": list_objects_ms,
        "bytes_per_trajectory": bytes_per_trajectory,
    }
