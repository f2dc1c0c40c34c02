"""SQLite's write-ahead log checkpointed by a thread of the lab's instead of inside whichever commit crosses 1000 pages."""

from __future__ import annotations

import time
from pathlib import Path

import sqlalchemy as sa

from storage import crud
from storage.db import WalCheckpointer, make_engine, session_factory, upgrade


def _fill(engine: sa.Engine, runs: int) -> None:
    with session_factory(engine)() as session:
        for index in range(runs):
            crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke",
                            config={"padding": "x" * 4000, "index": index})


def _wal_pages(path: Path) -> int:
    wal = path.with_name(path.name + "-wal")
    return (wal.stat().st_size // 4096) if wal.exists() else 0


def test_without_autocheckpoint_no_commit_checkpoints_and_the_checkpointer_does(tmp_path):
    path = tmp_path / "lab.db"
    engine = make_engine(f"sqlite:///{path}", autocheckpoint=False)
    upgrade(engine)
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA wal_autocheckpoint").scalar_one() == 0
    _fill(engine, 1500)  # each run is two pages or more: SQLite's own rule would have checkpointed by now
    assert _wal_pages(path) > 2000, "the log only grows while nobody checkpoints"
    checkpointer = WalCheckpointer(engine)
    busy, log, done = checkpointer.checkpoint()
    assert busy == 0 and log > 2000 and done == log, "everything in the log is copied into the database"
    # The next writer starts the log over from its beginning: it stops growing once checkpointed.
    size = _wal_pages(path)
    _fill(engine, 10)
    checkpointer.checkpoint()
    _fill(engine, 10)
    assert _wal_pages(path) == size
    with session_factory(engine, read_only=True)() as session:
        assert len(crud.list_runs(session, limit=10_000)) == 1520
    engine.dispose()


def test_the_default_engine_keeps_sqlites_own_checkpoints(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'lab.db'}")
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA wal_autocheckpoint").scalar_one() == 1000
    engine.dispose()


def test_the_lab_checkpoints_in_the_background_and_once_more_when_it_closes(tmp_path):
    from server.lab import Lab
    from server.settings import Settings

    lab = Lab.open(Settings(data_dir=tmp_path, viser_enabled=False, wal_checkpoint_seconds=0.05))
    # Another process's connection (a CLI command on the same file) keeps the log from being removed when
    # the lab's last connection closes, so what the lab's close did is visible.
    other = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    raw = other.raw_connection()
    try:
        checkpointer = lab.checkpointer
        assert checkpointer is not None
        with lab.engine.connect() as connection:
            assert connection.exec_driver_sql("PRAGMA wal_autocheckpoint").scalar_one() == 0
        _fill(lab.engine, 50)
        deadline = time.monotonic() + 30
        while checkpointer.checkpoints < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert checkpointer.checkpoints >= 2, "the thread checkpoints on its own"
        # Closing checkpoints once more, after the thread has stopped (held still here to count it).
        checkpointer._stop.set()
        checkpointer._thread.join()
        _fill(lab.engine, 50)
        before = checkpointer.checkpoints
        lab.close()
        assert checkpointer.checkpoints == before + 1
        _busy, log, done = raw.driver_connection.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()
        assert log == done
    finally:
        raw.close()
        other.dispose()


def test_zero_seconds_leaves_checkpoints_to_sqlite(tmp_path):
    from server.lab import Lab
    from server.settings import Settings

    lab = Lab.open(Settings(data_dir=tmp_path, viser_enabled=False, wal_checkpoint_seconds=0))
    try:
        assert lab.checkpointer is None
        with lab.engine.connect() as connection:
            assert connection.exec_driver_sql("PRAGMA wal_autocheckpoint").scalar_one() == 1000
    finally:
        lab.close()
