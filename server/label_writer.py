"""The label writer: one thread per server process that commits the API's label writes in groups.

Measured under 50 concurrent labellers (docs/server.md), a label write cost the server about 3.3 ms of
CPU when every request ran its own transaction on a worker thread, even with the writers queued on a
lock rather than in SQLite's busy handler: most of it handing requests to threads, waking the threads
queued on the lock and the ORM's per-transaction work. The writer takes what has queued up while it was writing,
writes the group in one transaction of two statements (one on PostgreSQL; ``crud.set_labels``) and answers each request's
future; a group that names a trajectory that does not exist (the foreign key refuses it, nothing is
written) is checked on a read connection and its other writes go in again. Requests queue on the event
loop without a thread of their own. A label is answered only once it is committed.
"""

from __future__ import annotations

import asyncio
import logging
import queue
import threading
from collections import defaultdict
from dataclasses import dataclass

import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from server.errors import NotFound
from storage import crud
from storage.models import Label, Trajectory

log = logging.getLogger("alan.server.labels")
MAX_GROUP = 256


@dataclass
class _Request:
    write: crud.LabelWrite
    loop: asyncio.AbstractEventLoop
    future: asyncio.Future[Label]


class LabelWriter:
    """Queue label writes from the event loop (``write``); one daemon thread commits them in groups of up to
    ``MAX_GROUP``, in arrival order, so the last write of a (trajectory, labeller) pair is its current label.
    Started on the first write, stopped by ``close`` (which commits what is queued first)."""

    def __init__(self, sessions: sessionmaker[Session], read_sessions: sessionmaker[Session]) -> None:
        self.sessions, self.read_sessions = sessions, read_sessions
        self._queue: queue.SimpleQueue[_Request | None] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self._closed = False

    async def write(self, write: crud.LabelWrite) -> Label:
        """The label ``write`` leaves, once committed; NotFound when its trajectory does not exist."""
        loop = asyncio.get_running_loop()
        request = _Request(write, loop, loop.create_future())
        self._start()
        self._queue.put(request)
        return await request.future

    def close(self) -> None:
        with self._lock:
            self._closed = True
            thread, self._thread = self._thread, None
        if thread is not None:
            self._queue.put(None)
            thread.join()

    def _start(self) -> None:
        with self._lock:
            assert not self._closed, "the label writer is closed"
            if self._thread is None:
                self._thread = threading.Thread(target=self._run, name="label-writer", daemon=True)
                self._thread.start()

    def _run(self) -> None:
        while True:
            first = self._queue.get()
            if first is None:
                return
            group = [first]
            while len(group) < MAX_GROUP:
                try:
                    more = self._queue.get_nowait()
                except queue.Empty:
                    break
                if more is None:
                    self._queue.put(None)  # stop after this group
                    break
                group.append(more)
            self._settle(group, self._commit(group))

    def _commit(self, group: list[_Request]) -> list[Label | BaseException]:
        try:
            try:
                # Optimistic: a label names a trajectory the operator was shown, so the whole group goes in
                # at once and the foreign key checks it; only a group it refuses is checked id by id.
                with self.sessions() as session:
                    return list(crud.set_labels(session, [request.write for request in group]))
            except KeyError:
                return self._checked(group)
        except Exception as error:  # every request of the group hears of it (a 500), the writer goes on
            log.exception("writing %d labels failed", len(group))
            return [error] * len(group)

    def _checked(self, group: list[_Request]) -> list[Label | BaseException]:
        """The group whose write the foreign key refused: which trajectories exist is read (before the write
        lock), the writes to those go in together, and the others are answered NotFound."""
        ids = {request.write.trajectory_id for request in group}
        with self.read_sessions() as session:
            known = set(session.scalars(sa.select(Trajectory.id).where(Trajectory.id.in_(ids))))
        outcomes: list[Label | BaseException] = [
            NotFound(f"no trajectory with id {request.write.trajectory_id}") for request in group
        ]
        valid = [number for number, request in enumerate(group) if request.write.trajectory_id in known]
        labels: list[Label | BaseException]
        try:
            with self.sessions() as session:
                labels = list(crud.set_labels(session, [group[number].write for number in valid]))
        except KeyError:
            # A trajectory went away since the check (its run was deleted): write each on its own.
            labels = [self._one(group[number].write) for number in valid]
        for number, label in zip(valid, labels, strict=True):
            outcomes[number] = label
        return outcomes

    def _one(self, write: crud.LabelWrite) -> Label | BaseException:
        try:
            with self.sessions() as session:
                return crud.set_labels(session, [write])[0]
        except KeyError:
            return NotFound(f"no trajectory with id {write.trajectory_id}")

    @staticmethod
    def _settle(group: list[_Request], outcomes: list[Label | BaseException]) -> None:
        by_loop: dict[asyncio.AbstractEventLoop, list[tuple[asyncio.Future[Label], Label | BaseException]]] = (
            defaultdict(list))
        for request, outcome in zip(group, outcomes, strict=True):
            by_loop[request.loop].append((request.future, outcome))
        for loop, answers in by_loop.items():
            try:
                loop.call_soon_threadsafe(_answer, answers)
            except RuntimeError:  # that loop has closed: nobody waits for these answers any more
                pass


def _answer(answers: list[tuple[asyncio.Future[Label], Label | BaseException]]) -> None:
    for future, outcome in answers:
        if future.done():  # the request was cancelled (its client went away)
            continue
        if isinstance(outcome, BaseException):
            future.set_exception(outcome)
        else:
            future.set_result(outcome)
