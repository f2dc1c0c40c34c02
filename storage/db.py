"""The database engine for a URL (the settings give SQLite under the data directory by default), migrations and sessions.

SQLite is opened in WAL mode (readers never block the writer), with foreign keys on, a 30 s busy
timeout and ``synchronous=NORMAL`` (with WAL a process crash loses no committed transaction; a power
cut may lose the last few, never consistency).
Transactions are begun by us, not by the sqlite3 module: write sessions start with
``BEGIN IMMEDIATE``, which takes the write lock up front and waits for it under the busy timeout;
a deferred transaction that reads first and writes later would instead fail at once with
"database is locked" whenever another writer committed in between. Sessions that only read ask
for ``read_only=True`` and start with a plain ``BEGIN``, so they never wait on a writer.

SQLite has one writer per database; within a process the writers queue on a lock of the engine's
(``WriterLock``), taken just before ``BEGIN IMMEDIATE`` and given back at commit or rollback. Without
it the threads of a busy server contend inside SQLite's busy handler, which sleeps with a back-off of
up to 100 ms between tries: measured under 50 concurrent label writers, a transaction held the lock
for 1.6 ms (p50) while waiting for it took up to 940 ms (p99). A lock hands over at once, in arrival
order. Other processes on the same file still meet the busy timeout. PostgreSQL needs no such lock
(writers there take row locks), so its engines get none: none of the above applies to them (no pragmas, no
``BEGIN IMMEDIATE``; transactions begin as the driver begins them, at READ COMMITTED).

PostgreSQL URLs go through psycopg 3 (``postgresql+psycopg://user:password@host:5432/alan``; a plain
``postgresql://`` gets that driver too). Many processes may start on one PostgreSQL database at once (a lab,
its CLI, a cluster's workers): ``upgrade`` holds an advisory lock while it migrates, so they migrate one
after the other and the later ones find nothing to do.
"""

from __future__ import annotations

import logging
import sqlite3
import threading
import time
from pathlib import Path
from typing import Any, cast

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from sqlalchemy.orm import Session, sessionmaker

log = logging.getLogger("alan.storage")

MIGRATIONS = Path(__file__).with_name("migrations")
BUSY_TIMEOUT_MS = 30_000
READ_ONLY = "alan_read_only"
# The advisory lock that serialises migrations on a PostgreSQL database (any constant the lab alone uses).
MIGRATION_LOCK = 0x616C616E  # "alan"


class WriterLock:
    """The one SQLite writer of a process. A write transaction takes it just before ``BEGIN IMMEDIATE``;
    the driver's connection gives it back once its commit or rollback has run (from whichever thread ends
    the transaction: FastAPI may close a session on another thread than the one that began it). A
    transaction that cannot have it within the busy timeout fails as SQLite itself would, rather than wait
    for ever (e.g. a thread that opened a second write transaction inside its first)."""

    def __init__(self, timeout_s: float) -> None:
        self._lock = threading.Lock()
        self.timeout_s = timeout_s

    def acquire(self) -> None:
        if not self._lock.acquire(timeout=self.timeout_s):
            raise TimeoutError(f"no SQLite write lock within {self.timeout_s:.0f} s: the database is locked")

    def release(self) -> None:
        self._lock.release()

    def connection_class(self) -> type[sqlite3.Connection]:
        """The sqlite3 connection class of an engine sharing this lock (``sqlite3.connect(factory=...)``)."""
        writer = self

        class WriterConnection(sqlite3.Connection):
            holds_writer = False

            def begin_write(self) -> None:
                writer.acquire()
                self.holds_writer = True
                try:
                    self.execute("BEGIN IMMEDIATE")
                except BaseException:
                    self._give_back()
                    raise

            def commit(self) -> None:
                try:
                    super().commit()
                finally:
                    self._give_back()

            def rollback(self) -> None:
                try:
                    super().rollback()
                finally:
                    self._give_back()

            def close(self) -> None:
                try:
                    super().close()
                finally:
                    self._give_back()

            def _give_back(self) -> None:
                if self.holds_writer:
                    self.holds_writer = False
                    writer.release()

        return WriterConnection


def make_engine(url: str | sa.URL, autocheckpoint: bool = True, **kwargs: Any) -> sa.Engine:
    """An engine for ``url``; SQLite gets WAL, foreign keys, a busy timeout and one writer at a time, PostgreSQL
    the psycopg 3 driver and connections checked before use (a restarted server leaves dead ones in the pool).

    ``autocheckpoint=False`` (SQLite only) turns SQLite's own WAL checkpoints off on the engine's connections:
    whoever owns the engine then checkpoints it from a thread of its own (``WalCheckpointer``)."""
    parsed = sa.make_url(url)
    if parsed.get_backend_name() == "postgresql":
        if parsed.drivername == "postgresql":
            parsed = parsed.set(drivername="postgresql+psycopg")
        if parsed.drivername == "postgresql+psycopg":
            try:
                import psycopg  # noqa: F401
            except ImportError as error:
                raise ImportError("a postgresql URL needs psycopg 3: pip install 'alan-lab[postgres]'") from error
    if parsed.get_backend_name() != "sqlite":
        return sa.create_engine(parsed, pool_pre_ping=True, **kwargs)
    writer = WriterLock(BUSY_TIMEOUT_MS / 1000)
    connect_args = {"timeout": BUSY_TIMEOUT_MS / 1000, "check_same_thread": False, "factory": writer.connection_class()}
    engine = sa.create_engine(parsed, connect_args=connect_args, **kwargs)
    sa.event.listen(engine, "connect", _configure_sqlite)
    if not autocheckpoint:
        sa.event.listen(engine, "connect", _no_autocheckpoint)
    sa.event.listen(engine, "begin", _begin_sqlite)
    return engine


def _no_autocheckpoint(dbapi_connection: Any, _record: Any) -> None:
    dbapi_connection.execute("PRAGMA wal_autocheckpoint=0")


class WalCheckpointer:
    """Checkpoints an SQLite engine's write-ahead log from a thread of its own, every ``interval`` seconds.

    SQLite's default is to checkpoint inside the commit that takes the log past 1000 pages: that commit
    then copies the log into the database file and syncs it, 5 to 25 ms here, while every writer queued
    behind it waits (measured: 0.6 % of small commits over 5 ms with the default, 0.03 % without; in a
    server that commit is as likely to be a label write as a trajectory's). With the engine made with
    ``autocheckpoint=False`` no commit does that work; this thread's PASSIVE checkpoints copy what no
    reader still needs, beside the writers, without taking the write lock. A checkpoint that cannot finish
    (a reader holds an old snapshot) is finished by a later one, as SQLite's own would be.
    """

    def __init__(self, engine: sa.Engine, interval: float = 1.0) -> None:
        assert engine.dialect.name == "sqlite", engine.dialect.name
        self.engine, self.interval = engine, interval
        self.checkpoints = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="alan-wal-checkpoint", daemon=True)

    def start(self) -> WalCheckpointer:
        self._thread.start()
        return self

    def checkpoint(self) -> tuple[int, int, int]:
        """One PASSIVE checkpoint now: (busy, pages in the log, pages checkpointed), as SQLite reports them."""
        raw = self.engine.raw_connection()
        try:
            # The connection is in autocommit mode (``_configure_sqlite``): the pragma runs outside a transaction.
            busy, pages, done = raw.driver_connection.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()  # type: ignore[union-attr]
        finally:
            raw.close()
        self.checkpoints += 1
        return int(busy), int(pages), int(done)

    def close(self) -> None:
        """Stop the thread, then checkpoint once more (what the last commits left in the log)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=30)
        try:
            self.checkpoint()
        except (sqlite3.Error, sa.exc.SQLAlchemyError):
            log.warning("the last WAL checkpoint failed; SQLite replays the log at the next open", exc_info=True)

    def _run(self) -> None:
        while not self._stop.wait(self.interval):
            try:
                self.checkpoint()
            except Exception:  # noqa: BLE001 - a failed checkpoint is retried at the next tick; the log stays valid
                log.warning("WAL checkpoint failed", exc_info=True)


def _begin_sqlite(connection: sa.Connection) -> None:
    if connection.get_execution_options().get(READ_ONLY, False):
        connection.exec_driver_sql("BEGIN")
    else:
        connection.connection.driver_connection.begin_write()  # type: ignore[union-attr]  # a WriterConnection


def _configure_sqlite(dbapi_connection: Any, _record: Any) -> None:
    # Take BEGIN away from the sqlite3 module, so that _begin_sqlite decides how transactions start.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    _use_wal(cursor)
    for pragma in (
        "foreign_keys=ON",
        f"busy_timeout={BUSY_TIMEOUT_MS}",
        "synchronous=NORMAL",
    ):
        cursor.execute(f"PRAGMA {pragma}")
    cursor.close()


def _use_wal(cursor: Any) -> None:
    """Put the file in WAL mode (a mode the file keeps). Changing the mode needs the file to itself, and SQLite
    refuses that at once with "database is locked" rather than through the busy handler, so processes that
    open a new file together (a lab and its jobs, a cluster's workers) would fail: retry until the busy
    timeout instead. A file already in WAL mode is left alone."""
    if str(cursor.execute("PRAGMA journal_mode").fetchone()[0]).lower() == "wal":
        return
    deadline = time.monotonic() + BUSY_TIMEOUT_MS / 1000
    while True:
        try:
            cursor.execute("PRAGMA journal_mode=WAL")
            return
        except sqlite3.OperationalError as error:
            if "locked" not in str(error) or time.monotonic() > deadline:
                raise
            time.sleep(0.02)


def alembic_config(engine: sa.Engine | None = None) -> Config:
    """An Alembic configuration pointing at the migrations inside this package."""
    config = Config()
    config.set_main_option("script_location", str(MIGRATIONS))
    if engine is not None:
        # ConfigParser interpolates "%": escape it (URL-quoted characters, e.g. a socket path).
        url = engine.url.render_as_string(hide_password=False)
        config.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    return config


def upgrade(engine: sa.Engine, revision: str = "head") -> None:
    """Bring the database to ``revision`` (the newest by default); the lab runs this on start."""
    config = alembic_config()
    with engine.begin() as connection:
        if connection.dialect.name == "postgresql":
            # Held until this transaction ends: concurrent upgrades of one database wait here, one at a time.
            connection.exec_driver_sql(f"SELECT pg_advisory_xact_lock({MIGRATION_LOCK})")
        config.attributes["connection"] = connection
        command.upgrade(config, revision)


def reader(engine: sa.Engine) -> sa.Engine:
    """The same engine (same pool) whose transactions only read: on SQLite they never take the write lock."""
    return engine.execution_options(**{READ_ONLY: True})


def session_factory(engine: sa.Engine, read_only: bool = False) -> sessionmaker[Session]:
    """Sessions bound to ``engine``; ``read_only`` ones never take SQLite's write lock.

    Objects stay usable after commit (``expire_on_commit=False``), so a crud function can commit and
    still hand back what it wrote.
    """
    return sessionmaker(bind=reader(engine) if read_only else engine, expire_on_commit=False)


def dialect_insert(session: Session, table: sa.Table) -> Any:
    """An INSERT of the session's dialect (SQLite's or PostgreSQL's), which knows ``on_conflict_do_update``."""
    from sqlalchemy.dialects import postgresql, sqlite

    name = session.get_bind().dialect.name
    assert name in ("sqlite", "postgresql"), f"no upsert for the {name} dialect"
    return (sqlite.insert if name == "sqlite" else postgresql.insert)(table)


def rows_affected(session: Session, statement: sa.Update | sa.Delete) -> int:
    """Execute an UPDATE or DELETE in ``session``; how many rows it matched."""
    # Session.execute is typed to return a plain Result, but a DML statement's result is a cursor's.
    return cast("sa.CursorResult[Any]", session.execute(statement)).rowcount
