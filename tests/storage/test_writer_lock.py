"""One SQLite writer per process: write transactions queue on the engine's lock, read-only ones never take it
(the same tests on PostgreSQL, which has no such lock: concurrent writers all land, readers never wait)."""

from __future__ import annotations

import threading

import pytest
import sqlalchemy as sa

from storage.db import WriterLock, reader


def test_writers_queue_and_the_lock_comes_back_after_commit_and_rollback(engine):
    with engine.begin() as connection:
        connection.exec_driver_sql("CREATE TABLE tally (n INTEGER)")
    def add(count: int) -> None:
        for _ in range(count):
            with engine.begin() as connection:
                connection.exec_driver_sql("INSERT INTO tally VALUES (1)")
    threads = [threading.Thread(target=add, args=(25,)) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    # SQLite: OperationalError; PostgreSQL: ProgrammingError (on PostgreSQL there is no lock, the writers all land).
    with pytest.raises(sa.exc.DBAPIError), engine.begin() as connection:
        connection.exec_driver_sql("INSERT INTO nowhere VALUES (1)")  # rolled back: the lock must come back
    with engine.begin() as connection:
        assert connection.exec_driver_sql("SELECT count(*) FROM tally").scalar_one() == 200


def test_a_reader_does_not_wait_for_a_writer(engine):
    with engine.begin() as connection:
        connection.exec_driver_sql("CREATE TABLE tally (n INTEGER)")
    with engine.begin() as writing:
        writing.exec_driver_sql("INSERT INTO tally VALUES (1)")
        with reader(engine).begin() as reading:  # same thread, while the write lock is held
            assert reading.exec_driver_sql("SELECT count(*) FROM tally").scalar_one() == 0


def test_a_writer_that_cannot_have_the_lock_fails_like_sqlite_instead_of_waiting_for_ever():
    lock = WriterLock(timeout_s=0.05)
    lock.acquire()
    with pytest.raises(TimeoutError, match="database is locked"):
        lock.acquire()
    lock.release()
    lock.acquire()
    lock.release()
