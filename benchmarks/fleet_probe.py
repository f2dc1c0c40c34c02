"""Trajectories per minute of a sampling fleet with 1, 2, … robots, and the update ratio its trainer kept.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.fleet_probe --preset smoke --trajectories 40 --robots 1 2
--out docs/results/fleet_smoke.json``. Each measurement explores a new run (kitchen1/cabinet, ``alan``) in its
own data directory under ``--work`` (SQLite there, the shipped segmenter), on one local Ray cluster of
``--cpus`` CPUs; ``--baseline`` adds the same run in one process (``core.explore.run_exploration``, no Ray).
``--asynchronous`` lets the robots sample without waiting for the trainer's update ratio (as the small and
paper presets do), so the ratio it keeps is measured rather than enforced.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from server.settings import Settings


def _config(preset: str, trajectories: int, asynchronous: bool) -> Any:
    from core.explore import explore_config

    config = explore_config(preset, "kitchen1", "cabinet", "alan", seed=0, trajectories=trajectories)
    if asynchronous:
        config = dataclasses.replace(config, schedule=dataclasses.replace(config.schedule, synchronous=False))
    return config


def _measure(work: Path, name: str, config: Any, fleet: Any) -> dict[str, Any]:
    """One run explored to its total in a fresh data directory; the loop's summary and the wall time."""
    from server.services.exploration import explore_run
    from server.services.runs import create_run
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    data_dir = work / name
    data_dir.mkdir(parents=True)
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    sessions = session_factory(engine)
    with sessions() as session:
        run_id = create_run(session, config.to_dict(), name).id
    started = time.perf_counter()
    summary = explore_run(sessions, TrajectoryStore(engine), data_dir, run_id, config, fleet=fleet)
    wall_s = time.perf_counter() - started
    engine.dispose()
    return {"name": name, "wall_s": wall_s, "wall_trajectories_per_minute": 60.0 * config.schedule.total_trajectories
            / wall_s, **{key: summary.get(key) for key in (
                "stored", "updates", "robots", "trajectories_per_minute", "warm_trajectories_per_minute",
                "updates_while_sampling", "update_ratio", "configured_update_ratio", "weights_versions")}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="smoke")
    parser.add_argument("--trajectories", type=int, default=40)
    parser.add_argument("--robots", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--cpus", type=int, default=2, help="the local Ray cluster's CPUs")
    parser.add_argument("--asynchronous", action="store_true")
    parser.add_argument("--baseline", action="store_true", help="also the same run in one process, without Ray")
    parser.add_argument("--work", type=Path, default=None, help="where the runs' data directories go (a temporary one)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = parser.parse_args(argv)

    from core.runtime import configure_threads
    from server.services.cluster import RayCluster, connected
    from server.services.fleet import Fleet

    configure_threads()
    load = os.getloadavg()
    config = _config(args.preset, args.trajectories, args.asynchronous)
    work = args.work or Path(tempfile.mkdtemp(prefix="alan-fleet-probe-"))
    cluster = RayCluster(local_cpus=args.cpus, temp_dir=work / "ray")
    measurements = []
    if args.baseline:
        measurements.append(_measure(work, "one-process", config, None))
        print(json.dumps(measurements[-1]), file=sys.stderr)
    with connected(cluster):
        for robots in args.robots:
            measurements.append(_measure(work, f"robots-{robots}", config, Fleet(cluster, robots)))
            print(json.dumps(measurements[-1]), file=sys.stderr)
    result = {"preset": args.preset, "trajectories": args.trajectories, "asynchronous": args.asynchronous,
              "cpus": args.cpus, "cpu_count": os.cpu_count(), "load_average_at_start": load,
              "rendering": Settings.from_env().mujoco_gl, "measurements": measurements}
    text = json.dumps(result, indent=2, sort_keys=True)
    if args.out is not None:
        args.out.write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
