"""Fixtures: a fresh migrated database per test (SQLite under tmp_path, and PostgreSQL: ``db_url``), sessions
and a store over it."""

from __future__ import annotations

import numpy as np
import pytest
import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.models import Run
from storage.store import TrajectoryStore


@pytest.fixture
def engine(db_url) -> sa.Engine:
    engine = make_engine(db_url)
    upgrade(engine)
    yield engine
    engine.dispose()


@pytest.fixture
def sessions(engine) -> sessionmaker[Session]:
    return session_factory(engine)


@pytest.fixture
def session(sessions) -> Session:
    with sessions() as session:
        yield session


@pytest.fixture
def store(engine) -> TrajectoryStore:
    return TrajectoryStore(engine)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)


@pytest.fixture
def run(session) -> Run:
    return crud.create_run(
        session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke", seed=3
    )
