"""The trajectory store: core's ReplaySink and ReplaySource over the lab database, with a bounded cache.

Frame encoding: one lossless PNG per frame, one row per frame in the ``frames`` table, written in
the same transaction as the trajectory's metadata and arrays. Why per frame and PNG:

- the UI's hot path, "show frame t of trajectory i", is one primary-key lookup that returns bytes
  the browser displays as they are: no decompression of a whole trajectory, no re-encoding;
- lossless, so the world model and the change metric see exactly the rendered pixels;
- one database holds everything, so a trajectory is all-or-nothing under a crash (no files to
  reconcile with rows) and works unchanged on PostgreSQL.

Training reads whole trajectories; those are decoded once and kept, decoded, in a least-recently
used cache bounded in bytes, so ``sample`` does not go back to the database every step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import sqlalchemy as sa

from core.types import Phase, Trajectory
from storage.cache import ByteBoundedCache
from storage.codecs import decode_array, decode_frames, encode_array, encode_frames, jsonable
from storage.db import reader, session_factory
from storage.models import Frame, TrajectoryArrays
from storage.models import Trajectory as TrajectoryRow

DEFAULT_CACHE_BYTES = 512 * 2**20


class DuplicateTrajectoryError(ValueError):
    """Raised when a run already has a trajectory at the index being appended."""


def _record_bytes(record: Trajectory) -> int:
    arrays = (
        record.frames,
        record.actions,
        record.proprio,
        record.change,
        record.change_sum,
        record.object_state,
    )
    return sum(array.nbytes for array in arrays)


def _read_only(record: Trajectory) -> Trajectory:
    # Cached records are shared between callers: nobody may change them in place.
    for array in (
        record.frames,
        record.actions,
        record.proprio,
        record.change,
        record.change_sum,
        record.object_state,
    ):
        array.flags.writeable = False
    if record.predicted_reward is not None:
        record.predicted_reward.flags.writeable = False
    return record


@dataclass(frozen=True)
class EncodedTrajectory:
    """A trajectory as the store writes it: its row's columns (but the run and index), its arrays and its
    frames' PNGs. Encoding is most of a write's CPU, so it happens before the transaction, and in an
    exploration process (``server.services.explore_process``) on that process's side of the pipe."""

    row: dict[str, Any]
    arrays: dict[str, bytes | None]
    pngs: list[bytes]


def normalised(trajectory: Trajectory) -> Trajectory:
    """What will be stored, as ``load`` will return it; copies, so that the caller's arrays stay theirs."""
    assert trajectory.change.ndim == 3, trajectory.change.shape
    return Trajectory(
        frames=trajectory.frames.copy(),
        actions=trajectory.actions.astype(np.float32),
        proprio=trajectory.proprio.astype(np.float32),
        change=trajectory.change.astype(bool),
        change_sum=trajectory.change_sum.astype(np.float32),
        object_state=trajectory.object_state.astype(np.float32),
        events=jsonable(trajectory.events),
        predicted_reward=None
        if trajectory.predicted_reward is None
        else trajectory.predicted_reward.astype(np.float32),
        phase=trajectory.phase,
        info=jsonable(trajectory.info),
    )


def encode_trajectory(stored: Trajectory) -> EncodedTrajectory:
    """The row, arrays and PNGs of a ``normalised`` trajectory."""
    frames, events = stored.frames, stored.events
    arrays: dict[str, bytes | None] = {
        name: encode_array(getattr(stored, name))
        for name in ("actions", "proprio", "object_state", "change", "change_sum")
    }
    arrays["predicted_reward"] = None if stored.predicted_reward is None else encode_array(stored.predicted_reward)
    row = {
        "phase": stored.phase,
        "length": stored.length,
        "height": frames.shape[1],
        "width": frames.shape[2],
        "change_total": float(stored.change_sum.sum()),
        "success": bool(events.get("success", False)),
        "event": events.get("event"),
        "events": events,
        "info": stored.info,
        "robot": stored.info.get("robot"),
        "weights_version": stored.info.get("weights_version"),
    }
    return EncodedTrajectory(row=row, arrays=arrays, pngs=encode_frames(frames))


class TrajectoryStore:
    """Stores finished trajectories of runs and serves them to trainers (batches) and the UI (frames).

    Implements ``core.types.ReplaySink`` and ``core.types.ReplaySource``. Safe to share between
    threads (the sampler appends while the trainer samples). Returned arrays are read-only views
    of the cache; copy before changing them.
    """

    def __init__(self, engine: sa.Engine, *, cache_bytes: int = DEFAULT_CACHE_BYTES) -> None:
        self.engine = engine
        self._write_sessions = session_factory(engine)
        self._reader = reader(engine)
        self._read_sessions = session_factory(engine, read_only=True)
        self.cache: ByteBoundedCache[Trajectory] = ByteBoundedCache(cache_bytes, _record_bytes)

    # Writing

    def append(self, run_id: int, index: int, trajectory: Trajectory) -> int:
        """Store ``trajectory`` as the ``index``-th of run ``run_id`` in one transaction; returns its id.

        Raises DuplicateTrajectoryError when the run already has that index.
        """
        stored = normalised(trajectory)
        row_id = self.insert(run_id, index, encode_trajectory(stored))
        self.keep(row_id, stored)
        return row_id

    def keep(self, row_id: int, stored: Trajectory) -> None:
        """Cache a ``normalised`` trajectory just written as row ``row_id``: the trainer usually samples what the
        sampler just appended, and this way does not decode it again."""
        self.cache.put(row_id, _read_only(stored))

    def insert(self, run_id: int, index: int, encoded: EncodedTrajectory) -> int:
        """``append``'s write alone, of a trajectory encoded already (``encode_trajectory``, which a process
        that explores runs before handing the write to the lab's): one transaction; returns the row's id.
        Raises DuplicateTrajectoryError when the run already has that index."""
        row = TrajectoryRow(run_id=run_id, index=index, **encoded.row)
        with self._write_sessions() as session:
            exists = session.scalar(
                sa.select(TrajectoryRow.id).where(
                    TrajectoryRow.run_id == run_id, TrajectoryRow.index == index
                )
            )
            if exists is not None:
                raise DuplicateTrajectoryError(f"run {run_id} already has trajectory {index} (id {exists})")
            session.add(row)
            try:
                session.flush()
            except sa.exc.IntegrityError as error:
                # Another writer may have stored that index since the check: PostgreSQL's writers do not queue
                # as SQLite's do, and the unique (run, index) constraint refuses the second. (Or the run is gone.)
                session.rollback()
                stored = session.scalar(sa.select(TrajectoryRow.id).where(
                    TrajectoryRow.run_id == run_id, TrajectoryRow.index == index))
                if stored is None:
                    raise
                raise DuplicateTrajectoryError(f"run {run_id} already has trajectory {index} (id {stored})") from error
            session.add(TrajectoryArrays(trajectory_id=row.id, **encoded.arrays))
            session.execute(
                sa.insert(Frame),
                [{"trajectory_id": row.id, "t": t, "png": png} for t, png in enumerate(encoded.pngs)],
            )
            session.commit()
        return row.id

    # Reading: the replay protocol

    def count(self, run_id: int) -> int:
        """Number of stored trajectories of the run."""
        with self._read_sessions() as session:
            return session.scalars(
                sa.select(sa.func.count()).select_from(TrajectoryRow).where(TrajectoryRow.run_id == run_id)
            ).one()

    def sample(
        self, run_id: int, batch: int, length: int, rng: np.random.Generator, newest: int | None = None
    ) -> dict[str, np.ndarray]:
        """``batch`` windows of ``length`` actions from the run's trajectories, time-major.

        Trajectories are drawn uniformly (with replacement) among those with at least ``length``
        actions, and a window start uniformly within each; with ``newest``, among the run's ``newest``
        trajectories of the highest index only. Keys: frames (length+1, B, H, W, 3) uint8, actions
        (length, B, A), change (length+1, B, C, C) float32, proprio (length+1, B, P).
        """
        assert batch > 0 and length > 0, (batch, length)
        assert newest is None or newest > 0, newest
        with self._read_sessions() as session:
            candidates = session.execute(
                sa.select(TrajectoryRow.id, TrajectoryRow.length)
                .where(TrajectoryRow.run_id == run_id, TrajectoryRow.length >= length)
                # An order every database gives: the one SQLite's (run, change) index has always returned here, so
                # SQLite runs sample as they did; PostgreSQL's unordered result followed its plan.
                .order_by(TrajectoryRow.change_total, TrajectoryRow.id)
            ).all()
            if newest is not None:
                recent = set(
                    session.scalars(
                        sa.select(TrajectoryRow.id)
                        .where(TrajectoryRow.run_id == run_id)
                        .order_by(TrajectoryRow.index.desc())
                        .limit(newest)
                    )
                )
                candidates = [candidate for candidate in candidates if candidate[0] in recent]
        if not candidates:
            among = f" among its {newest} newest" if newest is not None else ""
            raise ValueError(f"run {run_id} has no trajectory with at least {length} actions{among} to sample from")
        picks = rng.integers(len(candidates), size=batch)
        ids = [candidates[pick][0] for pick in picks]
        starts = rng.integers(0, np.array([candidates[pick][1] for pick in picks]) - length + 1)
        records = [self.get(trajectory_id) for trajectory_id in ids]
        windows = list(zip(records, starts.tolist(), strict=True))
        result = {
            "frames": np.stack([r.frames[s : s + length + 1] for r, s in windows], axis=1),
            "actions": np.stack([r.actions[s : s + length] for r, s in windows], axis=1),
            "change": np.stack([r.change[s : s + length + 1] for r, s in windows], axis=1).astype(np.float32),
            "proprio": np.stack([r.proprio[s : s + length + 1] for r, s in windows], axis=1),
        }
        assert result["frames"].shape[:2] == (length + 1, batch), result["frames"].shape
        assert result["actions"].shape[:2] == (length, batch), result["actions"].shape
        return result

    def top_by_change(self, run_id: int, n: int) -> Sequence[Trajectory]:
        """The ``n`` trajectories of the run with the largest total change, largest first (ties: lower index)."""
        with self._read_sessions() as session:
            ids = session.scalars(
                sa.select(TrajectoryRow.id)
                .where(TrajectoryRow.run_id == run_id)
                .order_by(TrajectoryRow.change_total.desc(), TrajectoryRow.index)
                .limit(n)
            ).all()
        return [self.get(trajectory_id) for trajectory_id in ids]

    def load(self, run_id: int, index: int) -> Trajectory:
        """The ``index``-th trajectory of the run, whole; KeyError when there is none."""
        with self._read_sessions() as session:
            trajectory_id = session.scalar(
                sa.select(TrajectoryRow.id).where(
                    TrajectoryRow.run_id == run_id, TrajectoryRow.index == index
                )
            )
        if trajectory_id is None:
            raise KeyError(f"run {run_id} has no trajectory {index}")
        return self.get(trajectory_id)

    # Reading: by trajectory id, for the UI

    def get(self, trajectory_id: int) -> Trajectory:
        """The trajectory with this id, whole (decoded once, then served from the cache)."""
        return self.cache.get(trajectory_id, lambda: self._read(trajectory_id))

    def frames(self, trajectory_id: int) -> np.ndarray:
        """All (T+1, H, W, 3) uint8 frames of a trajectory."""
        return self.get(trajectory_id).frames

    def change(self, trajectory_id: int) -> np.ndarray:
        """The (T+1, C, C) bool change images c_t of a trajectory."""
        return self.get(trajectory_id).change

    def frame_png(self, trajectory_id: int, t: int) -> bytes:
        """Frame x_t of a trajectory as the stored PNG bytes; KeyError when there is no such frame."""
        with self._reader.connect() as conn:
            png = conn.execute(
                sa.select(Frame.png).where(Frame.trajectory_id == trajectory_id, Frame.t == t)
            ).scalar_one_or_none()
        if png is None:
            raise KeyError(f"trajectory {trajectory_id} has no frame {t}")
        return png

    def frame_pngs(self, trajectory_id: int) -> list[bytes]:
        """Every frame of a trajectory as its stored PNG, in order (what an export packs without re-encoding)."""
        with self._reader.connect() as conn:
            pngs = list(conn.execute(
                sa.select(Frame.png).where(Frame.trajectory_id == trajectory_id).order_by(Frame.t)
            ).scalars())
        if not pngs:
            raise KeyError(f"no trajectory with id {trajectory_id}")
        return pngs

    def _read(self, trajectory_id: int) -> Trajectory:
        with self._read_sessions() as session:
            row = session.get(TrajectoryRow, trajectory_id)
            if row is None:
                raise KeyError(f"no trajectory with id {trajectory_id}")
            arrays = session.get_one(TrajectoryArrays, trajectory_id)
            pngs = session.scalars(
                sa.select(Frame.png).where(Frame.trajectory_id == trajectory_id).order_by(Frame.t)
            ).all()
        predicted = None if arrays.predicted_reward is None else decode_array(arrays.predicted_reward)
        record = Trajectory(
            frames=decode_frames(list(pngs)),
            actions=decode_array(arrays.actions),
            proprio=decode_array(arrays.proprio),
            change=decode_array(arrays.change),
            change_sum=decode_array(arrays.change_sum),
            object_state=decode_array(arrays.object_state),
            events=row.events,
            predicted_reward=predicted,
            phase=cast(Phase, row.phase),
            info=row.info,
        )
        return _read_only(record)
