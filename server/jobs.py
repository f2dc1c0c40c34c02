"""The job manager: a bounded pool of worker threads running registered job kinds, recorded in the Job table."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import sqlalchemy as sa
from sqlalchemy.orm import Session, sessionmaker

from core.types import Cancelled
from server.events import EventBus
from server.ledger import JobLedger
from server.settings import Settings
from storage.models import Status
from storage.store import TrajectoryStore

log = logging.getLogger("alan.jobs")

TERMINAL = (Status.FINISHED, Status.FAILED, Status.STOPPED, Status.INTERRUPTED)
"""States a job never leaves; "queued" and "running" are the live ones. A cancelled job ends "stopped",
one stopped by a server shutdown ends "interrupted" (and can be resumed)."""


class JobResources(Protocol):
    """What a job may use of the lab that runs it (``server.lab.Lab`` is one): its settings and data
    directory, the database and the trajectory store."""

    @property
    def settings(self) -> Settings: ...

    @property
    def data_dir(self) -> Path: ...

    @property
    def engine(self) -> sa.Engine: ...

    @property
    def sessions(self) -> sessionmaker[Session]: ...

    @property
    def read_sessions(self) -> sessionmaker[Session]: ...

    @property
    def store(self) -> TrajectoryStore: ...


class RunBusy(RuntimeError):
    """A run already has a live job that owns it."""


class JobStopped(Cancelled):
    """Raised inside a job by ``JobContext.check_stop``; ``reason`` is "cancel" or "shutdown"."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


@dataclass
class JobContext:
    """What a running job sees: its parameters, the lab's resources, progress reporting and the stop signal."""

    job_id: int
    kind: str
    run_id: int | None
    params: dict[str, Any]
    lab: JobResources
    bus: EventBus
    ledger: JobLedger
    operator: str | None = None  # who submitted the job (what it creates is attributed to them)
    _stop: threading.Event = field(default_factory=threading.Event)
    _stop_reason: str = "cancel"
    _last_write: float = 0.0
    running: bool = False

    def should_stop(self) -> bool:
        """True once the job was cancelled or the server is shutting down; poll it at safe points."""
        return self._stop.is_set()

    def check_stop(self) -> None:
        """Raise ``JobStopped`` at a safe point if a stop was asked for."""
        if self._stop.is_set():
            raise JobStopped(self._stop_reason)

    @property
    def stopped_status(self) -> Status:
        """The state a job ends in when it stops early."""
        return Status.INTERRUPTED if self._stop_reason == "shutdown" else Status.STOPPED

    def progress(self, event: dict[str, Any]) -> None:
        """A core ``ProgressCallback``: publish the event and record it (with a heartbeat) on the job row.

        ``done``/``total`` give the fraction; ``job_kind`` names the job's kind (``kind`` is the event's own
        when it has one, such as "trajectory" or "trial"); writes to the database are throttled to a few per second,
        the bus gets every event.
        """
        done, total = event.get("done"), event.get("total")
        fraction = None
        if isinstance(done, int | float) and isinstance(total, int | float) and total > 0:
            fraction = max(0.0, min(1.0, float(done) / float(total)))
        self.bus.publish(
            "progress",
            {"job_id": self.job_id, "kind": self.kind, "run_id": self.run_id, "fraction": fraction, **event,
             "job_kind": self.kind},
        )
        now = time.monotonic()
        final = fraction is not None and fraction >= 1.0
        if final or now - self._last_write >= 0.25:
            self._last_write = now
            self.ledger.progress(self.job_id, fraction, event, owns_run=JOB_KINDS[self.kind].owns_run)

    def request_stop(self, reason: str) -> None:
        self._stop_reason = reason
        self._stop.set()


JobFunction = Callable[[JobContext], dict[str, Any] | None]


@dataclass(frozen=True)
class JobKind:
    """A kind of job the manager can run. ``owns_run``: the job's state drives its run's state.
    ``check_params(params, settings)`` raises ValueError for parameters the job would refuse on this lab, so the
    API can answer 422 instead of queueing a job that fails."""

    name: str
    function: JobFunction
    description: str
    owns_run: bool = False
    check_params: Callable[[dict[str, Any], Settings], object] | None = None


JOB_KINDS: dict[str, JobKind] = {}


def register_job_kind(kind: JobKind) -> JobKind:
    """Make a job kind available to ``JobManager.submit`` (server/job_kinds registers the built-in ones)."""
    JOB_KINDS[kind.name] = kind
    return kind


class JobManager:
    """Runs jobs on ``workers`` threads; more jobs queue. Every outcome, an exception included, is recorded.

    ``start`` marks jobs left live by a previous process as interrupted; ``shutdown`` asks running jobs
    to stop at a safe point (they checkpoint and end "interrupted") and waits for them.
    """

    def __init__(self, lab: JobResources, ledger: JobLedger, bus: EventBus, workers: int,
                 heartbeat_seconds: float) -> None:
        self._lab = lab
        self._ledger = ledger
        self._bus = bus
        self._workers = workers
        self._heartbeat_seconds = heartbeat_seconds
        self._lock = threading.Lock()
        self._contexts: dict[int, JobContext] = {}
        self._futures: dict[int, Future[None]] = {}
        self._executor: ThreadPoolExecutor | None = None
        self._closing = threading.Event()
        self._heartbeat_thread: threading.Thread | None = None

    def start(self) -> list[int]:
        """Recover from a previous process and open the pool. Returns the ids marked interrupted."""
        interrupted = self._ledger.interrupt_live_jobs()
        for job_id, run_id in interrupted:
            self._bus.publish("job", {"job_id": job_id, "run_id": run_id, "status": "interrupted"})
        self._executor = ThreadPoolExecutor(max_workers=self._workers, thread_name_prefix="alan-job")
        self._heartbeat_thread = threading.Thread(target=self._heartbeat, name="alan-heartbeat", daemon=True)
        self._heartbeat_thread.start()
        return [job_id for job_id, _ in interrupted]

    def submit(self, kind: str, params: dict[str, Any], run_id: int | None = None, operator: str | None = None) -> int:
        """Queue a job of a registered kind; returns its id. ``operator`` names who submitted it (recorded with
        the job; None from the command line)."""
        if kind not in JOB_KINDS:
            raise KeyError(f"unknown job kind {kind!r}; known: {sorted(JOB_KINDS)}")
        assert self._executor is not None and not self._closing.is_set(), "the job manager is not running"
        job_kind = JOB_KINDS[kind]
        with self._lock:
            if job_kind.owns_run and run_id is not None:
                busy = self._live_job_of_run(run_id)
                if busy is not None:
                    raise RunBusy(f"run {run_id} already has live job {busy}")
            job_id = self._ledger.create(kind, params, run_id, run_state=Status.QUEUED if job_kind.owns_run else None,
                                         operator=operator)
            context = JobContext(job_id=job_id, kind=kind, run_id=run_id, params=params, lab=self._lab,
                                 bus=self._bus, ledger=self._ledger, operator=operator)
            self._contexts[job_id] = context
            self._futures[job_id] = self._executor.submit(self._execute, job_kind, context)
        self._bus.publish("job", {"job_id": job_id, "kind": kind, "run_id": run_id, "status": "queued"})
        return job_id

    def cancel(self, job_id: int) -> bool:
        """Ask a live job of this process to stop; a queued one never starts. False if it is not live here."""
        with self._lock:
            context = self._contexts.get(job_id)
        if context is None:
            return False
        context.request_stop("cancel")
        return True

    def live_job_of_run(self, run_id: int) -> int | None:
        """The live job that owns the run, if any."""
        with self._lock:
            return self._live_job_of_run(run_id)

    def _live_job_of_run(self, run_id: int) -> int | None:
        for job_id, context in self._contexts.items():
            if context.run_id == run_id and JOB_KINDS[context.kind].owns_run:
                return job_id
        return None

    def live_count(self) -> int:
        with self._lock:
            return len(self._contexts)

    def wait(self, job_id: int, timeout: float | None = None) -> None:
        """Block until the job's thread is done (tests and the CLI use it)."""
        with self._lock:
            future = self._futures.get(job_id)
        if future is not None:
            future.result(timeout=timeout)

    def shutdown(self, timeout: float) -> None:
        """Stop live jobs at a safe point, wait up to ``timeout`` seconds, close the pool."""
        self._closing.set()
        with self._lock:
            contexts = list(self._contexts.values())
            futures = list(self._futures.values())
        for context in contexts:
            context.request_stop("shutdown")
        deadline = time.monotonic() + timeout
        for future in futures:
            try:
                future.result(timeout=max(0.0, deadline - time.monotonic()))
            except Exception:  # noqa: BLE001 - already recorded by _execute; here we only wait
                log.warning("a job did not stop within the shutdown timeout")
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
        if self._heartbeat_thread is not None:
            self._heartbeat_thread.join(timeout=self._heartbeat_seconds + 1)

    def _heartbeat(self) -> None:
        while not self._closing.wait(self._heartbeat_seconds):
            with self._lock:
                running = [job_id for job_id, context in self._contexts.items() if context.running]
            try:
                self._ledger.heartbeat(running)
            except Exception:  # noqa: BLE001 - a locked or closing database only skips one beat
                log.warning("heartbeat skipped", exc_info=True)

    def _execute(self, kind: JobKind, context: JobContext) -> None:
        job_id = context.job_id
        run_state = kind.owns_run
        try:
            if context.should_stop():
                self._finish(context, context.stopped_status, None, None)
                return
            self._ledger.mark_running(job_id, run_state=Status.RUNNING if run_state else None)
            context.running = True
            self._bus.publish("job", {"job_id": job_id, "kind": kind.name, "run_id": context.run_id, "status": "running"})
            try:
                result = kind.function(context)
            except Cancelled:
                self._finish(context, context.stopped_status, None, None)
                return
            except Exception as error:  # noqa: BLE001 - a failing job must never take the server down
                log.exception("job %s (%s) failed", job_id, kind.name)
                self._finish(context, Status.FAILED, None, f"{type(error).__name__}: {error}")
                return
            status = context.stopped_status if context.should_stop() else Status.FINISHED
            self._finish(context, status, result, None)
        except Exception:  # noqa: BLE001 - recording itself failed (database gone); keep the thread alive
            log.exception("job %s could not be recorded", job_id)
        finally:
            with self._lock:
                self._contexts.pop(job_id, None)
                self._futures.pop(job_id, None)

    def _finish(self, context: JobContext, status: Status, result: dict[str, Any] | None, error: str | None) -> None:
        owns_run = JOB_KINDS[context.kind].owns_run
        self._ledger.finish(context.job_id, status, result, error, run_state=status if owns_run else None)
        self._bus.publish(
            "job",
            {
                "job_id": context.job_id,
                "kind": context.kind,
                "run_id": context.run_id,
                "status": status.value,
                "error": error,
            },
        )
