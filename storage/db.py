"""The database engine for a URL (the settings give SQLite under the data directory by default), migrations and sessions.

SQLite is opened in WAL mode (readers never block the writer), with foreign keys on, a 30 s busy
timeout and ``synchronous=NORMAL`` (with WAL a process crash loses no committed transaction; a power
cut may lose the last few, never consistency).
Transactions are begun by us, not by the sqlite3 module: write sessions start with
``BEGIN IMMEDIATE``, which takes the write lock up front and waits for it under the busy timeout;
a deferred transaction that reads first and writes later would instead fail at once with
"database is locked" whenever another writer committed in between. Sessions that only read ask
for ``read_only=True`` and start with a plain ``BEGIN``, so they never wait on a writer.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, cast

import sqlalchemy as sa
from alembic import command
from alembic.config import Config
from sqlalchemy.orm import Session, sessionmaker

MIGRATIONS = Path(__file__).with_name("migrations")
BUSY_TIMEOUT_MS = 30_000
READ_ONLY = "alan_read_only"


def make_engine(url: str, **kwargs: Any) -> sa.Engine:
    """An engine for ``url``; SQLite gets WAL, foreign keys and a busy timeout."""
    if not url.startswith("sqlite"):
        return sa.create_engine(url, pool_pre_ping=True, **kwargs)
    connect_args = {"timeout": BUSY_TIMEOUT_MS / 1000, "check_same_thread": False}
    engine = sa.create_engine(url, connect_args=connect_args, **kwargs)
    sa.event.listen(engine, "connect", _configure_sqlite)
    sa.event.listen(engine, "begin", _begin_sqlite)
    return engine


def _configure_sqlite(dbapi_connection: Any, _record: Any) -> None:
    # Take BEGIN away from the sqlite3 module, so that _begin_sqlite decides how transactions start.
    dbapi_connection.isolation_level = None
    cursor = dbapi_connection.cursor()
    for pragma in (
        "journal_mode=WAL",
        "foreign_keys=ON",
        f"busy_timeout={BUSY_TIMEOUT_MS}",
        "synchronous=NORMAL",
    ):
        cursor.execute(f"PRAGMA {pragma}")
    cursor.close()


def _begin_sqlite(connection: sa.Connection) -> None:
    read_only = connection.get_execution_options().get(READ_ONLY, False)
    connection.exec_driver_sql("BEGIN" if read_only else "BEGIN IMMEDIATE")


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


def rows_affected(session: Session, statement: sa.Update | sa.Delete) -> int:
    """Execute an UPDATE or DELETE in ``session``; how many rows it matched."""
    # Session.execute is typed to return a plain Result, but a DML statement's result is a cursor's.
    return cast("sa.CursorResult[Any]", session.execute(statement)).rowcount
