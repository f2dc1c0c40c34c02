"""An exploration run in a process of its own, supervised from the job's worker thread.

The run's loop (``core.explore.run_exploration``) runs in a spawned child: a crash in the simulator or a
native library ends the job, not the lab, and the server's process never loads torch, MuJoCo and the
models (docs/server.md measures both, and that the labellers' latency on two cores did not change: the job
takes CPU, not the GIL, from the requests). The lab's process keeps every write, so SQLite's writers still
queue on the one lock per process instead of polling each other across processes:

- the child encodes each trajectory (the PNGs, the arrays: most of a write's CPU) and sends it; the lab's
  side inserts it (``TrajectoryStore.insert``) and answers with its id or the error, which the child raises
  as its own store would have;
- the child reads (the trainer's batches, a resumed run's earlier trajectories) through a store of its
  own on the same database, which WAL lets it do beside the writers;
- progress events and metrics come over the same queue, in order, and go where the loop's would in the
  lab's process (the event bus, the job row, the Metric table);
- a stop (cancel, shutdown) sets an event the child's loop polls at its safe points, so it checkpoints and
  ends as it would in a thread; a child that dies is a failed job (the run resumes from its checkpoint),
  and a child whose lab dies exits at once, before it could write a checkpoint over the next session's.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import queue
import threading
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from core.types import Cancelled, ProgressCallback, Trajectory
from storage.store import EncodedTrajectory, TrajectoryStore, encode_trajectory, normalised

if TYPE_CHECKING:
    from core.explore import ExploreConfig

log = logging.getLogger("alan.exploration")

POLL_SECONDS = 0.2
JOIN_SECONDS = 30.0


class ExplorationProcessFailed(RuntimeError):
    """The exploration's process raised, or died without saying why."""


def explore_in_process(url: str, data_dir: Path, run_id: int, config: ExploreConfig, store: TrajectoryStore, *,
                       progress: ProgressCallback, should_stop: Callable[[], bool],
                       metrics: Callable[[int, dict[str, float]], None]) -> dict[str, Any]:
    """``run_exploration(config, ...)`` of run ``run_id`` in a spawned process on the database ``url``, writing
    through ``store``; returns its summary. Raises ``Cancelled`` when it stopped at ``should_stop``'s request
    and ``ExplorationProcessFailed`` when it failed or died."""
    context = multiprocessing.get_context("spawn")
    outbox, inbox, stop = context.Queue(), context.Queue(), context.Event()
    process = context.Process(target=_child, name=f"alan-explore-{run_id}", daemon=True,
                              args=(url, str(data_dir), run_id, config.to_dict(), outbox, inbox, stop))
    process.start()
    log.info("run %d explores in process %d", run_id, process.pid)
    try:
        while True:
            if should_stop():
                stop.set()
            try:
                message = outbox.get(timeout=POLL_SECONDS)
            except queue.Empty:
                if not process.is_alive():
                    raise ExplorationProcessFailed(
                        f"the exploration process of run {run_id} died (exit code {process.exitcode})") from None
                continue
            kind = message[0]
            if kind == "append":
                _, target_run, index, encoded = message
                try:
                    inbox.put(("stored", store.insert(target_run, index, encoded)))
                except Exception as error:  # the child raises it where its store would have
                    inbox.put(("error", error))
            elif kind == "event":
                progress(message[1])
            elif kind == "metrics":
                metrics(message[1], message[2])
            elif kind == "done":
                return message[1]
            elif kind == "cancelled":
                raise Cancelled(message[1])
            else:
                assert kind == "failed", kind
                raise ExplorationProcessFailed(f"run {run_id}: {message[1]}\n--- in the exploration process ---\n"
                                               f"{message[2]}")
    finally:
        stop.set()
        process.join(JOIN_SECONDS)
        if process.is_alive():
            log.warning("the exploration process %d of run %d did not end; killing it", process.pid, run_id)
            process.kill()
            process.join()
        outbox.close()
        inbox.close()


class _ForwardingStore:
    """The child's store: reads its own, writes through the lab's process."""

    def __init__(self, local: TrajectoryStore, outbox: Any, inbox: Any) -> None:
        self.local, self.outbox, self.inbox = local, outbox, inbox

    def append(self, run_id: int, index: int, trajectory: Trajectory) -> int:
        stored = normalised(trajectory)
        encoded: EncodedTrajectory = encode_trajectory(stored)
        self.outbox.put(("append", run_id, index, encoded))
        kind, value = self.inbox.get()
        if kind == "error":
            raise value
        self.local.keep(value, stored)
        return value

    def count(self, run_id: int) -> int:
        return self.local.count(run_id)

    def sample(self, run_id: int, batch: int, length: int, rng: Any, newest: int | None = None) -> dict[str, Any]:
        return self.local.sample(run_id, batch, length, rng, newest)

    def load(self, run_id: int, index: int) -> Trajectory:
        return self.local.load(run_id, index)

    def top_by_change(self, run_id: int, n: int) -> Any:
        return self.local.top_by_change(run_id, n)


def _exit_with_parent() -> None:
    """A thread that ends this process when the lab's process is gone (killed, crashed): nothing may go on
    training and checkpointing a run that a restarted lab resumes."""
    parent = multiprocessing.parent_process()
    assert parent is not None, "run as a multiprocessing child"

    def watch() -> None:
        multiprocessing.connection.wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def _child(url: str, data_dir: str, run_id: int, config: dict[str, Any], outbox: Any, inbox: Any, stop: Any) -> None:
    _exit_with_parent()
    from core.explore import ExploreConfig, run_exploration
    from storage.db import make_engine

    engine = make_engine(url)
    try:
        store = _ForwardingStore(TrajectoryStore(engine), outbox, inbox)
        summary = run_exploration(ExploreConfig.from_dict(config), store, run_id, data_dir=Path(data_dir),
                                  progress=lambda event: outbox.put(("event", event)), should_stop=stop.is_set,
                                  metrics=lambda step, values: outbox.put(("metrics", step, dict(values))))
    except Cancelled as stopped:
        outbox.put(("cancelled", str(stopped)))
    except BaseException as error:
        outbox.put(("failed", f"{type(error).__name__}: {error}", traceback.format_exc()))
    else:
        outbox.put(("done", summary))
    finally:
        engine.dispose()
        outbox.close()
        outbox.join_thread()
