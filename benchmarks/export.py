"""The LeRobotDataset export of a paper-sized run: 150 stored trajectories of 20 steps (real 128² kitchen frames),
exported as PNG images and as AV1 video; seconds (wall and process CPU), milliseconds a trajectory and megabytes.

Run alone: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.export --trajectories 150 --json``; ``alan bench``
measures it too (``export_*`` figures).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks.storage import kitchen_frames, trajectory_from
from server.services.export import export_lerobot
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore

PROPRIO = 15


def measure_export(tmp_dir: str | Path, frames: np.ndarray, trajectories: int = 150) -> dict[str, float]:
    """Store ``trajectories`` trajectories around ``frames`` in a fresh database, then export the run twice
    (images, video) through a store with a cold cache, as the export job reads it."""
    tmp_dir = Path(tmp_dir)
    tmp_dir.mkdir(parents=True, exist_ok=True)
    engine = make_engine(f"sqlite:///{tmp_dir / 'alan.db'}")
    upgrade(engine)
    try:
        with session_factory(engine)() as session:
            run = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="paper")
        rng = np.random.default_rng(0)
        writer = TrajectoryStore(engine, cache_bytes=0)
        for index in range(trajectories):
            record = trajectory_from(frames, rng)
            record.proprio = rng.normal(size=(len(frames), PROPRIO)).astype(np.float32)
            writer.append(run.id, index, record)
        figures: dict[str, float] = {"export_trajectories": float(trajectories),
                                     "export_frames": float(trajectories * len(frames))}
        for mode, video in (("images", False), ("video", True)):
            started, cpu = time.perf_counter(), time.process_time()
            summary = export_lerobot(engine, TrajectoryStore(engine), [run.id], tmp_dir / mode, video=video)
            seconds = time.perf_counter() - started
            figures[f"export_{mode}_cpu_s"] = time.process_time() - cpu
            assert summary["episodes"] == trajectories, summary
            figures[f"export_{mode}_s"] = seconds
            figures[f"export_{mode}_ms_per_trajectory"] = 1000.0 * seconds / trajectories
            figures[f"export_{mode}_mb"] = summary["bytes"] / 2**20
        return figures
    finally:
        engine.dispose()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=150)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    frames = kitchen_frames(steps=args.steps, image_size=args.image_size)
    with tempfile.TemporaryDirectory(prefix="alan-export-bench-") as scratch:
        figures = measure_export(scratch, frames, args.trajectories)
    if args.json:
        print(json.dumps(figures, sort_keys=True))
    else:
        for name, value in figures.items():
            print(f"{name}: {value:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
