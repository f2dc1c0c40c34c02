"""Fixtures of the benchmark tools' tests."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest


@dataclass
class StoreCopy:
    """A copy of the session's explored store in a test's own folder: its folder, the explored run's id, an engine
    (writable) and the TrajectoryStore over it. The test disposes of ``engine`` before a tool opens the store."""

    folder: Path
    run_id: int
    engine: Any
    store: Any


@pytest.fixture
def store_copy(explored_run, tmp_path) -> Iterator[StoreCopy]:
    from storage.db import make_engine
    from storage.store import TrajectoryStore

    source, run_id, _ = explored_run
    folder = tmp_path / "cell"
    shutil.copytree(source, folder)
    engine = make_engine(f"sqlite:///{folder / 'alan.db'}")
    yield StoreCopy(folder=folder, run_id=run_id, engine=engine, store=TrajectoryStore(engine))
    engine.dispose()
