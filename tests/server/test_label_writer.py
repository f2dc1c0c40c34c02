"""The label writer: concurrent writes committed in groups, each answered with its own outcome."""

from __future__ import annotations

import asyncio
from dataclasses import replace

import pytest

from server.errors import NotFound
from server.label_writer import LabelWriter
from storage import crud

from .conftest import add_run


@pytest.fixture
def settings(settings, db_url):
    """This module's labs run on SQLite and on PostgreSQL (``db_url``)."""
    return replace(settings, db_url=db_url)


def test_concurrent_writes_each_get_their_own_answer_and_the_last_one_wins(lab):
    _, ids = add_run(lab, successes=(True, False))
    writer = LabelWriter(lab.sessions, lab.read_sessions)

    async def label_all() -> list:
        writes = [crud.LabelWrite(ids[number % 2], f"op{number % 3}", number % 2 == 0, f"#{number}")
                  for number in range(30)]
        writes.insert(7, crud.LabelWrite(10**9, "op0", True, "nowhere"))
        return await asyncio.gather(*(writer.write(write) for write in writes), return_exceptions=True)

    try:
        outcomes = asyncio.run(label_all())
    finally:
        writer.close()
    assert isinstance(outcomes[7], NotFound) and "no trajectory" in outcomes[7].detail
    labels = outcomes[:7] + outcomes[8:]
    assert [label.note for label in labels] == [f"#{number}" for number in range(30)]
    with lab.read_sessions() as session:
        current = {(label.trajectory_id, label.labeller): label.note
                   for trajectory_id in ids for label in crud.current_labels(session, trajectory_id)}
        history = sum(len(crud.label_history(session, trajectory_id)) for trajectory_id in ids)
    last = {}
    for number in range(30):
        last[(ids[number % 2], f"op{number % 3}")] = f"#{number}"
    assert current == last and history == 30


def test_a_closed_writer_takes_no_more_writes(lab):
    writer = LabelWriter(lab.sessions, lab.read_sessions)
    writer.close()
    with pytest.raises(AssertionError, match="closed"):
        asyncio.run(writer.write(crud.LabelWrite(1, "op", True)))
