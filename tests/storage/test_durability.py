"""A writer SIGKILLed in the middle of appending leaves a sound database and no partial trajectory (SQLite and
PostgreSQL)."""

from __future__ import annotations

import os
import re
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import sqlalchemy as sa

from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.models import Frame, Trajectory, TrajectoryArrays
from storage.store import TrajectoryStore
from tests.integrity import integrity_problems
from tests.storage.factories import make_trajectory

REPO = Path(__file__).resolve().parents[2]

WRITER = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    import sqlalchemy as sa
    from storage.db import make_engine
    from storage.store import TrajectoryStore
    from tests.storage.factories import make_trajectory

    url, run_id, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    engine = make_engine(url)
    store = TrajectoryStore(engine)
    rng = np.random.default_rng(int(time.time() * 1000) % 2**32)
    index = store.count(run_id)
    if mode == "pause":
        store.append(run_id, index, make_trajectory(rng, steps=10, size=64))
        print("appended", index, flush=True)

        def hang_before_commit(connection):
            print("committing", flush=True)
            time.sleep(60)

        sa.event.listen(engine, "commit", hang_before_commit)
        store.append(run_id, index + 1, make_trajectory(rng, steps=10, size=64))
    else:
        while True:
            store.append(run_id, index, make_trajectory(rng, steps=10, size=64))
            print("appended", index, flush=True)
            index += 1
    """
)


def start_writer(tmp_path: Path, url: str, run_id: int, mode: str) -> subprocess.Popen:
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    env = {**os.environ, "PYTHONPATH": str(REPO), "ALAN_TORCH_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, str(script), url, str(run_id), mode],
        stdout=subprocess.PIPE,
        text=True,
        cwd=REPO,
        env=env,
    )


def read_until(process: subprocess.Popen, marker: str) -> list[str]:
    lines = []
    for line in process.stdout:
        lines.append(line.strip())
        if line.startswith(marker):
            return lines
    raise AssertionError(f"writer exited (rc {process.wait()}) before printing {marker!r}: {lines}")


def kill(process: subprocess.Popen) -> list[str]:
    process.send_signal(signal.SIGKILL)
    rest = process.stdout.read().splitlines()
    process.wait()
    assert process.returncode == -signal.SIGKILL, process.returncode
    return rest


def assert_sound(engine: sa.Engine, run_id: int) -> int:
    """The backend's integrity checks pass, and every visible trajectory has its arrays and all its frames;
    returns the count."""
    assert integrity_problems(engine) == []
    with engine.connect() as connection:
        rows = connection.execute(
            sa.select(Trajectory.id, Trajectory.length, Trajectory.index).where(Trajectory.run_id == run_id)
        ).all()
        for trajectory_id, length, _ in rows:
            frames = connection.scalar(
                sa.select(sa.func.count()).select_from(Frame).where(Frame.trajectory_id == trajectory_id)
            )
            assert frames == length + 1, (trajectory_id, frames)
            assert (
                connection.scalar(
                    sa.select(TrajectoryArrays.trajectory_id).where(
                        TrajectoryArrays.trajectory_id == trajectory_id
                    )
                )
                == trajectory_id
            )
        assert sorted(index for _, _, index in rows) == list(range(len(rows)))
    store = TrajectoryStore(engine)
    for index in range(len(rows)):
        assert store.load(run_id, index).frames.shape == (11, 64, 64, 3)
    return len(rows)


def fresh_database(url: str) -> tuple[sa.Engine, str, int]:
    engine = make_engine(url)
    upgrade(engine)
    with session_factory(engine)() as session:
        run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke")
    return engine, url, run.id


def test_kill_inside_the_transaction_leaves_no_trace(tmp_path, db_url):
    engine, url, run_id = fresh_database(db_url)
    writer = start_writer(tmp_path, url, run_id, "pause")
    read_until(writer, "committing")  # every row of trajectory 1 is written, the commit is not
    kill(writer)
    assert assert_sound(engine, run_id) == 1
    # The database stays writable: the killed writer's lock died with it.
    store = TrajectoryStore(engine)
    store.append(run_id, 1, make_trajectory(np.random.default_rng(0), steps=10, size=64))
    assert assert_sound(engine, run_id) == 2
    engine.dispose()


def test_kills_at_random_moments_never_leave_a_partial_trajectory(tmp_path, db_url):
    engine, url, run_id = fresh_database(db_url)
    rng = np.random.default_rng(0)
    acknowledged = 0
    for _ in range(3):
        writer = start_writer(tmp_path, url, run_id, "loop")
        lines = read_until(writer, "appended")
        time.sleep(float(rng.uniform(0.0, 0.15)))
        lines += kill(writer)
        acknowledged = max(
            [acknowledged] + [int(index) + 1 for index in re.findall(r"appended (\d+)", " ".join(lines))]
        )
        count = assert_sound(engine, run_id)
        # What the writer was told is stored, is stored; at most the one in flight may also have landed.
        assert acknowledged <= count <= acknowledged + 1, (acknowledged, count)
        acknowledged = count
    engine.dispose()


def test_the_soundness_check_sees_an_orphaned_row(engine, store, run, rng):
    trajectory_id = store.append(run.id, 0, make_trajectory(rng, steps=2))
    assert integrity_problems(engine) == []
    orphan = sa.insert(Frame).values(trajectory_id=trajectory_id + 1000, t=0, png=b"x")
    if engine.dialect.name == "sqlite":
        # A plain sqlite3 connection: foreign keys are off unless a connection turns them on.
        with sqlite3.connect(engine.url.database) as connection:
            compiled = orphan.compile(dialect=engine.dialect)
            connection.execute(str(compiled), tuple(compiled.params.values()))
    else:
        with engine.begin() as connection:
            # The replica role fires no triggers, the foreign keys' included, for this transaction.
            connection.exec_driver_sql("SET LOCAL session_replication_role = replica")
            connection.execute(orphan)
    problems = integrity_problems(engine)
    assert any("1 rows of frames whose trajectories row is gone" in problem for problem in problems), problems
