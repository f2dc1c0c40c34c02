"""Exports of stored runs as a LeRobotDataset v3.0 (``storage.export.lerobot``): ``alan export lerobot``, the
"export_lerobot" job and the archive the dashboard downloads.

One episode per stored trajectory. A trajectory of T actions has T + 1 frames; frame t holds x_t, the
proprioception, the change image c_t and a_t; the last frame has no action, so its ``action`` is zeros and
``next.done`` is true. A run that is still exploring exports the trajectories stored when the export
started (the store only ever holds finished ones); later ones are left out, and the run's state and count
are recorded in meta/info.json.
"""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import re
import shutil
import tarfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np
import sqlalchemy as sa
from sqlalchemy.orm import Session

from core.types import Cancelled, ProgressCallback
from server.errors import Conflict, NotFound, Unprocessable
from server.services.runs import is_reach_run
from storage.models import Label, Run
from storage.models import Trajectory as TrajectoryRow
from storage.store import TrajectoryStore

NAME_PATTERN = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
IMAGE_KEY = "observation.images.policy"
MAX_RUNS = 64


def task_of(kitchen: str, target: str) -> str:
    """The task string of a setting, as LeRobot policies conditioned on language read it."""
    return f"explore the {target} in {kitchen}"


def lab_version() -> str:
    try:
        return importlib.metadata.version("alan-lab")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


@dataclass(frozen=True)
class RunSnapshot:
    """A run and the trajectories an export takes from it, fixed when the export starts."""

    run: Run
    trajectories: list[TrajectoryRow]
    labels: dict[int, list[Label]]


def check_name(name: str) -> str:
    """A dataset (and archive) name: letters, digits, '-' and '_', so it cannot name a path."""
    if not NAME_PATTERN.match(name):
        raise Unprocessable(f"export name {name!r} must match {NAME_PATTERN.pattern}")
    return name


def snapshot(session: Session, run_ids: Sequence[int]) -> list[RunSnapshot]:
    """The runs to export and their stored trajectories and current labels, read in one transaction.

    NotFound for an id that names no run; Unprocessable for no runs, repeated ids, goal-reaching
    companion runs, runs of different image or change sizes, or nothing stored.
    """
    if not run_ids:
        raise Unprocessable("name at least one run to export")
    if len(run_ids) > MAX_RUNS:
        raise Unprocessable(f"an export takes at most {MAX_RUNS} runs, got {len(run_ids)}")
    if len(set(run_ids)) != len(run_ids):
        raise Unprocessable(f"run ids repeat: {list(run_ids)}")
    snapshots = []
    for run_id in run_ids:
        run = session.get(Run, run_id)
        if run is None:
            raise NotFound(f"no run with id {run_id}")
        if is_reach_run(run):
            raise Unprocessable(f"run {run_id} holds goal-reaching trials, not exploration data")
        rows = list(session.scalars(sa.select(TrajectoryRow).where(TrajectoryRow.run_id == run_id)
                                    .order_by(TrajectoryRow.index)))
        labels: dict[int, list[Label]] = {row.id: [] for row in rows}
        if rows:
            for label in session.scalars(sa.select(Label).where(Label.trajectory_id.in_(list(labels)))
                                         .order_by(Label.labeller)):
                labels[label.trajectory_id].append(label)
        snapshots.append(RunSnapshot(run, rows, labels))
    if not any(item.trajectories for item in snapshots):
        raise Unprocessable(f"runs {list(run_ids)} have no stored trajectories yet")
    sizes = {(row.height, row.width) for item in snapshots for row in item.trajectories}
    if len(sizes) > 1:
        raise Unprocessable(f"one dataset holds one image size; these runs have {sorted(sizes)}")
    changes = {(item.run.config or {}).get("change", {}).get("change_size") for item in snapshots if item.trajectories}
    if len(changes - {None}) > 1:
        raise Unprocessable(f"one dataset holds one change-image size; these runs have {sorted(changes - {None})}")
    return snapshots


def _episode_columns() -> dict[str, Any]:
    import pyarrow as pa

    label = pa.struct([("labeller", pa.string()), ("success", pa.bool_()), ("note", pa.string()),
                       ("updated_at", pa.string())])
    return {"alan/run_id": pa.int64(), "alan/trajectory_id": pa.int64(), "alan/trajectory_index": pa.int64(),
            "alan/kitchen": pa.string(), "alan/target": pa.string(), "alan/method": pa.string(),
            "alan/seed": pa.int64(), "alan/preset": pa.string(), "alan/phase": pa.string(),
            "alan/oracle_success": pa.bool_(), "alan/oracle_event": pa.string(), "alan/oracle_step": pa.int64(),
            "alan/labels": pa.list_(label)}


def episode_metadata(run: Run, row: TrajectoryRow, labels: list[Label]) -> dict[str, Any]:
    """The extra columns of a trajectory's row in meta/episodes: its origin, the oracle's verdict and every
    operator's current label."""
    step = (row.events or {}).get("step")
    return {"alan/run_id": run.id, "alan/trajectory_id": row.id, "alan/trajectory_index": row.index,
            "alan/kitchen": run.kitchen, "alan/target": run.target, "alan/method": run.method,
            "alan/seed": run.seed, "alan/preset": run.preset, "alan/phase": row.phase,
            "alan/oracle_success": bool(row.success), "alan/oracle_event": row.event,
            "alan/oracle_step": None if step is None else int(step),
            "alan/labels": [{"labeller": label.labeller, "success": bool(label.success), "note": label.note,
                             "updated_at": label.updated_at.isoformat()} for label in labels]}


def episode_values(frames: np.ndarray, proprio: np.ndarray, actions: np.ndarray, change: np.ndarray) -> dict[str, np.ndarray]:
    """A stored trajectory's arrays as the dataset's per-frame features (T + 1 frames)."""
    steps = len(actions)
    done = np.zeros(steps + 1, dtype=bool)
    done[-1] = True
    return {IMAGE_KEY: frames, "observation.state": proprio.astype(np.float32),
            "action": np.concatenate([actions, np.zeros((1, actions.shape[1]), actions.dtype)]).astype(np.float32),
            "observation.change": change.astype(np.uint8), "next.done": done}


def _features(snapshots: list[RunSnapshot], store: TrajectoryStore, video: bool) -> dict[str, Any]:
    from core.kitchen.env import ACTION_NAMES, PROPRIO_NAMES
    from storage.export.lerobot import Feature

    first = next(row for item in snapshots for row in item.trajectories)
    record = store.get(first.id)
    change = record.change.shape[1:]
    assert record.proprio.shape[1] == len(PROPRIO_NAMES), record.proprio.shape
    assert record.actions.shape[1] == len(ACTION_NAMES), record.actions.shape
    return {
        IMAGE_KEY: Feature("video" if video else "image", (first.height, first.width, 3), ["height", "width", "channels"]),
        "observation.state": Feature("float32", (len(PROPRIO_NAMES),), list(PROPRIO_NAMES)),
        "action": Feature("float32", (len(ACTION_NAMES),), list(ACTION_NAMES)),
        "observation.change": Feature("uint8", (int(change[0]), int(change[1])), ["height", "width"]),
        "next.done": Feature("bool", (1,)),
    }


def _run_info(item: RunSnapshot) -> dict[str, Any]:
    run = item.run
    return {"id": run.id, "name": run.name, "kitchen": run.kitchen, "target": run.target, "method": run.method,
            "seed": run.seed, "preset": run.preset, "status": run.status.value,
            "exported_trajectories": len(item.trajectories), "config": run.config}


def _prepare(out_dir: Path) -> bool:
    """Make ``out_dir`` ready for the dataset; True when this call created it."""
    if out_dir.exists() and not out_dir.is_dir():
        raise Conflict(f"{out_dir} is a file, not a directory")
    if out_dir.exists() and any(out_dir.iterdir()):
        raise Conflict(f"{out_dir} is not empty; export into a new or empty directory")
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    return created


def export_lerobot(engine: sa.Engine, store: TrajectoryStore, run_ids: Sequence[int], out_dir: Path, *,
                   video: bool = False, progress: ProgressCallback | None = None,
                   should_stop: Callable[[], bool] | None = None) -> dict[str, Any]:
    """Write the runs' stored trajectories as one LeRobotDataset v3.0 in ``out_dir`` (new or empty), images
    as PNG (``video`` False) or AV1 video. What fails or is cancelled leaves ``out_dir`` as it was."""
    from storage.db import session_factory
    from storage.export.lerobot import LeRobotWriter

    with session_factory(engine, read_only=True)() as session:
        snapshots = snapshot(session, run_ids)
    out_dir = out_dir.resolve()
    created = _prepare(out_dir)
    total = sum(len(item.trajectories) for item in snapshots)
    started = dt.datetime.now(dt.UTC)
    try:
        extra = {"alan": {"version": lab_version(), "exported_at": started.isoformat(),
                          "last_frame": "a trajectory of T actions is T + 1 frames; the last frame's action is "
                                        "zeros and its next.done is true",
                          "runs": [_run_info(item) for item in snapshots]}}
        writer = LeRobotWriter(out_dir, _fps(), _features(snapshots, store, video), robot_type="franka_panda",
                               episode_columns=_episode_columns(), extra_info=extra)
        done = 0
        for item in snapshots:
            task = task_of(item.run.kitchen, item.run.target)
            for row in item.trajectories:
                if should_stop is not None and should_stop():
                    raise Cancelled("export cancelled")
                record = store.get(row.id)
                values = episode_values(record.frames, record.proprio, record.actions, record.change)
                # The store's frames are lossless PNGs of exactly these pixels: packed as they are.
                pngs = None if video else {IMAGE_KEY: store.frame_pngs(row.id)}
                writer.add_episode(values, task, episode_metadata(item.run, row, item.labels[row.id]), pngs)
                done += 1
                if progress is not None:
                    progress({"kind": "export", "done": done, "total": total, "run_id": item.run.id,
                              "trajectory_index": row.index})
        info = writer.close()
    except BaseException:
        _discard(out_dir, created)
        raise
    seconds = (dt.datetime.now(dt.UTC) - started).total_seconds()
    files = [path for path in out_dir.rglob("*") if path.is_file()]
    return {"root": str(out_dir), "episodes": info["total_episodes"], "frames": info["total_frames"],
            "tasks": info["total_tasks"], "video": video, "runs": [item.run.id for item in snapshots],
            "files": len(files), "bytes": sum(path.stat().st_size for path in files), "seconds": seconds}


def _fps() -> int:
    from core.kitchen.env import CONTROL_HZ

    return CONTROL_HZ


def _discard(out_dir: Path, created: bool) -> None:
    if created:
        shutil.rmtree(out_dir, ignore_errors=True)
        return
    for child in out_dir.iterdir():
        if child.is_dir():
            shutil.rmtree(child, ignore_errors=True)
        else:
            child.unlink(missing_ok=True)


def archive(root: Path, archive_path: Path, name: str) -> int:
    """Pack the dataset at ``root`` into an uncompressed tar whose members all lie under ``name/`` (regular
    files only, relative names, no '..'); returns its size in bytes."""
    check_name(name)
    root = root.resolve()
    with tarfile.open(archive_path, "w") as tar:
        for path in sorted(root.rglob("*")):
            if path.is_symlink() or not path.is_file():
                continue
            relative = PurePosixPath(path.resolve().relative_to(root).as_posix())
            assert ".." not in relative.parts and not relative.is_absolute(), relative
            member = tar.gettarinfo(str(path), arcname=f"{name}/{relative}")
            member.uid = member.gid = 0
            member.uname = member.gname = ""
            member.mode = 0o644
            with path.open("rb") as handle:
                tar.addfile(member, handle)
    return archive_path.stat().st_size


def export_params(params: dict[str, Any]) -> tuple[list[int], bool, str]:
    """(run ids, video, name) from an "export_lerobot" job's parameters; ValueError when one is not valid.
    The output always lies under the lab's data directory: no parameter names a path."""
    unknown = set(params) - {"runs", "video", "name"}
    if unknown:
        raise ValueError(f"unknown export parameters {sorted(unknown)}; known: name, runs, video")
    runs = params.get("runs")
    if not isinstance(runs, list) or not runs or not all(isinstance(r, int) and not isinstance(r, bool) for r in runs):
        raise ValueError("runs must be a non-empty list of run ids")
    video = params.get("video", False)
    if not isinstance(video, bool):
        raise ValueError("video must be true or false")
    name = params.get("name") or f"alan-runs-{'-'.join(map(str, runs[:8]))}"
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        raise ValueError(f"export name {name!r} must match {NAME_PATTERN.pattern}")
    return runs, video, name


def export_dir(data_dir: Path, job_id: int) -> Path:
    """Where the export job ``job_id`` writes its archive."""
    return data_dir / "exports" / f"job-{job_id}"


def archive_of(data_dir: Path, job_id: int, kind: str, status: str, result: dict[str, Any] | None) -> Path:
    """The archive a finished export job wrote: NotFound for another kind of job or a vanished file,
    Conflict while it is still running (or when it failed)."""
    if kind != "export_lerobot":
        raise NotFound(f"job {job_id} is a {kind!r} job, not an export")
    if status != "finished" or not result or "archive" not in result:
        raise Conflict(f"export job {job_id} is {status}; its archive is there once it has finished")
    folder = export_dir(data_dir, job_id).resolve()
    path = (data_dir / result["archive"]).resolve()
    if path.parent != folder or not path.is_file():
        raise NotFound(f"the archive of export job {job_id} is gone")
    return path
