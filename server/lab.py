"""The lab: the long-lived objects one server process shares between requests and worker threads."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from server.auth import FailureLimit, OperatorCache, SessionCookies, session_key
from server.events import EventBus
from server.jobs import JobManager
from server.label_writer import LabelWriter
from server.ledger import JobLedger
from server.services.renders import FrameRenders
from server.settings import Settings
from storage.db import WalCheckpointer, make_engine, session_factory, upgrade
from storage.store import TrajectoryStore


@dataclass
class Lab:
    """Engine, sessions, trajectory store, event bus, job manager and label writer of one server process, and
    what authenticates its requests (the operator cache, the session cookies, the failed-attempt limit).

    ``open`` upgrades the database; the app's lifespan then starts the job manager and the Viser view.
    """

    settings: Settings
    engine: sa.Engine
    sessions: sessionmaker[Session]
    read_sessions: sessionmaker[Session]
    store: TrajectoryStore
    bus: EventBus = field(default_factory=EventBus)
    ledger: JobLedger = field(init=False)
    jobs: JobManager = field(init=False)
    operators: OperatorCache = field(init=False)
    cookies: SessionCookies = field(init=False)
    failures: FailureLimit = field(init=False)
    labels: LabelWriter = field(init=False)
    renders: FrameRenders = field(init=False)
    checkpointer: WalCheckpointer | None = None

    def __post_init__(self) -> None:
        settings = self.settings
        self.ledger = JobLedger(self.sessions)
        self.renders = FrameRenders(self.settings.data_dir / "cache" / "renders")
        self.jobs = JobManager(self, self.ledger, self.bus, settings.workers, settings.heartbeat_seconds)
        self.operators = OperatorCache(self.read_sessions, settings.auth_cache_seconds)
        self.cookies = SessionCookies(session_key(settings.session_key_path, settings.session_key),
                                      settings.session_lifetime_seconds)
        self.failures = FailureLimit(settings.auth_failure_limit, settings.auth_failure_window_seconds)
        self.labels = LabelWriter(self.sessions, self.read_sessions)

    @property
    def data_dir(self) -> Path:
        """Where this lab's runs, checkpoints, segmenter and caches live; its jobs pass it down to core."""
        return self.settings.data_dir

    @classmethod
    def open(cls, settings: Settings) -> Lab:
        """The lab over the settings' database. On SQLite, with ``wal_checkpoint_seconds`` > 0, no request's
        commit checkpoints the write-ahead log: a thread of the lab's does (``storage.db.WalCheckpointer``)."""
        background = settings.wal_checkpoint_seconds > 0
        engine = open_database(settings, autocheckpoint=not background)
        checkpointer = (WalCheckpointer(engine, settings.wal_checkpoint_seconds).start()
                        if background and engine.dialect.name == "sqlite" else None)
        return cls(
            settings=settings,
            engine=engine,
            sessions=session_factory(engine),
            read_sessions=session_factory(engine, read_only=True),
            store=TrajectoryStore(engine),
            checkpointer=checkpointer,
        )

    def close(self) -> None:
        self.labels.close()
        self.renders.close()
        if self.checkpointer is not None:
            self.checkpointer.close()
        self.engine.dispose()


def open_database(settings: Settings, autocheckpoint: bool = True) -> sa.Engine:
    """An engine on the settings' database, migrated to the newest revision; the data directory is made first
    (the default SQLite file lives in it). ``autocheckpoint``: ``storage.db.make_engine``'s."""
    settings.data_dir.mkdir(parents=True, exist_ok=True)
    engine = make_engine(settings.database_url, autocheckpoint=autocheckpoint)
    upgrade(engine)
    return engine


@contextmanager
def opened_database(settings: Settings, autocheckpoint: bool = True) -> Iterator[sa.Engine]:
    """``open_database`` for a command: the engine is disposed on the way out, so a command run in-process (the
    tests, a notebook) leaves no pooled connection for the garbage collector to find open."""
    engine = open_database(settings, autocheckpoint=autocheckpoint)
    try:
        yield engine
    finally:
        engine.dispose()
