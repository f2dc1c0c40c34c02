"""How much the Viser view slows the sampler: kitchen steps per second with and without a browser watching.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.viser --json`` (not one of ``alan bench``'s figures).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.live import free_port
from benchmarks.viser_client import HeadlessClient, wait_for_session


def sampler_rate(data_dir: Path, with_view: bool, trajectories: int = 4, image_size: int = 128) -> dict[str, Any]:
    """Run the sampler (random actions, 20-step trajectories into the store) on a worker thread, as a lab
    job does, with one (headless) browser of the Viser view watching the run (``with_view``) or the view
    off; return its rates.

    The change labeller is left out (all-False change images): it costs the same with or without the
    view, and the figure of interest is what the view takes from the kitchen's stepping and rendering.
    """
    from core.explore.rollout import RandomActor, collect_trajectory
    from core.kitchen import AlanKitchenEnv
    from server.lab import Lab
    from server.settings import Settings
    from server.viser.view import ViserView
    from storage import crud

    settings = Settings(data_dir=data_dir, viser_port=free_port(), viser_enabled=with_view)
    lab = Lab.open(settings)
    view = ViserView(settings, lab)
    result: dict[str, Any] = {}
    client: HeadlessClient | None = None
    try:
        with lab.sessions() as session:
            run_id = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="random", preset="smoke").id
        if with_view:
            view.start()
            deadline = time.monotonic() + 300
            while view.status == "starting" and time.monotonic() < deadline:
                time.sleep(0.2)
            assert view.status == "ready", view.status
            client = HeadlessClient(settings.viser_port)
            wait_for_session(view, set()).watch(run_id)

        def sample() -> None:
            env = AlanKitchenEnv(kitchen="kitchen1", target="cabinet", image_size=image_size)
            rng = np.random.default_rng(0)
            assert env.action_space.shape is not None
            actor = RandomActor(env.action_space.shape[0], rng, check_stop=lambda: None)

            def labeller(frames: np.ndarray) -> np.ndarray:
                return np.zeros((len(frames), 32, 32), dtype=bool)

            steps = 0
            env_seconds = 0.0
            started = time.perf_counter()
            for index in range(trajectories):
                trajectory, timings = collect_trajectory(env, actor, labeller, seed=index, phase="random")
                lab.store.append(run_id, index, trajectory)
                steps += trajectory.length
                env_seconds += timings.env
            wall = time.perf_counter() - started
            env.close()
            result.update(
                steps=steps,
                env_steps_per_second=steps / env_seconds,
                trajectories_per_minute=60.0 * trajectories / wall,
                wall_seconds=wall,
            )

        sampler = threading.Thread(target=sample, name="alan-job-sampler")
        sampler.start()
        sampler.join()
        result["view_updates"] = view.updates
        result["view_loop_cpu_fraction"] = view.busy_seconds / result["wall_seconds"]
    finally:
        if client is not None:
            client.close()
        view.stop()
        lab.close()
    return {"with_view": with_view, **result}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--trajectories", type=int, default=4)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    figures = {}
    for with_view in (False, True):
        with tempfile.TemporaryDirectory() as directory:
            figures["with_view" if with_view else "without_view"] = sampler_rate(Path(directory), with_view, args.trajectories)
            print(f"{'with' if with_view else 'without'} view: {figures['with_view' if with_view else 'without_view']}", file=sys.stderr)
    without, with_ = figures["without_view"], figures["with_view"]
    figures["slowdown"] = 1.0 - with_["env_steps_per_second"] / without["env_steps_per_second"]
    print(json.dumps(figures) if args.json else figures)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
