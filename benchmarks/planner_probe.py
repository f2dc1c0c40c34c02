"""Does planning move the target more than random actions do? One trained model, many planners, same starts.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.planner_probe --setting kitchen1/cabinet --seed 10 --json``.

The exploration loop's first stage, then a controlled comparison: ``random`` trajectories with the
exploration protocol fill a store, the method's networks train ``updates`` times on it (world model,
ensembles, AWR on the top trajectories, as the trainer does), and then every actor variant acts from
the same fresh start states (``reset(seed)``: the kitchen as authored, the arm at the visual prior).
For each trajectory it records what the simulator says happened to the target (its largest
displacement from the start: door angle in rad, panel travel or body travel in m), the oracle's
success and the summed change label Σc. Planner variants differ only in their CEM settings, so the
comparison isolates the planner; the science test (``tests/core/explore/test_planning_science.py``)
runs a small version of it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

VARIANTS: dict[str, dict[str, Any]] = {
    "cem": {},
    "cem_independent_best": {"shared_noise": False, "execute": "best"},
    "cem_independent_mean": {"shared_noise": False, "execute": "mean"},
    "cem_shared_best": {"shared_noise": True, "execute": "best"},
    "cem_shared_mean": {"shared_noise": True, "execute": "mean"},
    "cem_shared_sample": {"shared_noise": True, "execute": "sample"},
    "cem_256x3": {"candidates": 256, "iterations": 3, "elites": 32},
}
"""Planner variants: overrides of the run's ``CEMConfig`` ("cem" is the lab's planner; "cem_independent_best"
is wave 1's, each candidate with its own latent draws and the best one executed); ``random`` and ``policy``
(AWR alone) are actors too."""

PLANNER_VARIANTS: dict[str, dict[str, Any]] = {
    "cem_previous": {"initial_mean": "previous"},
}
"""Variants of the run's ``PlannerConfig`` beside its CEM: "cem_previous" warm-starts alan's and ec's CEM from the
previous plan (docs/science.md §31)."""

ACTION_DIM = 7  # the kitchen's 6-DOF end-effector command plus the gripper


@dataclass(frozen=True)
class Outcome:
    """One evaluated trajectory."""

    actor: str
    start: int
    motion: float
    success: bool
    change_sum: float
    seconds: float
    metrics: dict[str, float]
    commands: dict[str, float]  # benchmarks.action_stats's figures of the trajectory's executed actions


def train_agent(config: Any, store: Any, run_id: int, updates: int, rng: np.random.Generator,
                device: torch.device, progress: Callable[[str], None]) -> Any:
    """The trainer's schedule run synchronously: ``updates`` network updates, AWR every ``awr_every``."""
    from core.explore.agent import ExplorationAgent

    schedule = config.schedule
    agent = ExplorationAgent(config, device)
    for update in range(updates):
        agent.train_step(store.sample(run_id, schedule.batch_size, schedule.batch_length, rng))
        if agent.method.trains_policy and update % schedule.awr_every == 0:
            agent.update_policy(store.top_by_change(run_id, schedule.awr_top_n))
        if (update + 1) % 50 == 0:
            progress(f"update {update + 1}/{updates}")
    return agent


def evaluate(config: Any, trained: Any, env: Any, labeller: Callable, actors: Sequence[str],
             starts: Sequence[int], device: torch.device, progress: Callable[[str], None]) -> list[Outcome]:
    """Every actor from every start state; planners share ``trained``'s weights."""
    from benchmarks.action_stats import action_figures
    from core.explore.actors import method_actor
    from core.explore.agent import ExplorationAgent
    from core.explore.rollout import Actor, RandomActor, collect_trajectory

    outcomes = []
    for name in actors:
        agent = trained
        if name in VARIANTS or name in PLANNER_VARIANTS:
            cem = dataclasses.replace(config.planner.cem, **VARIANTS.get(name, {}))
            planner = dataclasses.replace(config.planner, cem=cem, **PLANNER_VARIANTS.get(name, {}))
            agent = ExplorationAgent(dataclasses.replace(config, planner=planner), device)
            agent.load_weights(trained.weights())
        elif name == "policy":
            agent = ExplorationAgent(dataclasses.replace(config, method="awr"), device)
            agent.load_weights({key: value for key, value in trained.weights().items() if key in agent.networks})
        for start in starts:
            sequence = np.random.SeedSequence([start, 7])
            actor: Actor
            if name == "random":
                actor = RandomActor(ACTION_DIM, np.random.default_rng(sequence), lambda: None)
            else:
                generator = torch.Generator(device=device).manual_seed(int(sequence.generate_state(1)[0]))
                actor = method_actor(agent, generator, lambda: None)
            began = time.perf_counter()
            trajectory, _ = collect_trajectory(env, actor, labeller, "explore", seed=start)
            outcomes.append(Outcome(name, start, env.objects.max_motion(env.target, trajectory.object_state),
                                    bool(trajectory.success), float(trajectory.change_sum.sum()),
                                    time.perf_counter() - began, actor.metrics(),
                                    action_figures(trajectory.actions[None])))
        rows = [outcome for outcome in outcomes if outcome.actor == name]
        progress(f"{name}: motion {np.mean([r.motion for r in rows]):.3f}, successes {sum(r.success for r in rows)}, "
                 f"change {np.mean([r.change_sum for r in rows]):.1f}")
    return outcomes


def probe(kitchen: str, target: str, seed: int, random_trajectories: int, updates: int, starts: int,
          actors: Sequence[str], data_dir: Path, preset: str = "paper", method: str = "alan",
          work_dir: Path | None = None,
          overrides: dict[str, Any] | None = None, progress: Callable[[str], None] = lambda message: None,
          segmenter: Any = None) -> dict[str, Any]:
    """Collect, train, evaluate; returns the config used and every outcome. ``data_dir`` is the lab's
    (its segmenter, else the shipped one, labels the trajectories)."""
    from core.change import change_images
    from core.change.checkpoints import load_segmenter
    from core.explore import resolve
    from core.explore.loop import trajectory_seed
    from core.explore.rollout import RandomActor, collect_trajectory
    from core.kitchen import AlanKitchenEnv
    from core.runtime import configure_threads, select_device
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade
    from storage.store import TrajectoryStore

    config = resolve(preset, kitchen=kitchen, target=target, method=method, seed=seed, **(overrides or {}))
    configure_threads()  # as the loop does: two spinning OpenMP threads per process stall a shared 2-core machine
    device = select_device(config.device)
    torch.manual_seed(seed)
    segmenter = segmenter or load_segmenter(data_dir, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=config.env.image_size,
                         episode_length=config.env.episode_length, reset_mode=config.env.reset_mode,
                         controller=config.env.controller)
    with tempfile.TemporaryDirectory(dir=work_dir) as scratch:
        engine = make_engine(f"sqlite:///{Path(scratch) / 'probe.db'}")
        upgrade(engine)
        with session_factory(engine)() as session:
            run_id = crud.create_run(session, kitchen=kitchen, target=target, method=method, preset=preset,
                                     config=config.to_dict(), name="planner probe").id
        store = TrajectoryStore(engine)
        interventions = 0
        for index in range(random_trajectories):
            rng = np.random.default_rng(np.random.SeedSequence([seed, index, 7]))
            trajectory, _ = collect_trajectory(env, RandomActor(ACTION_DIM, rng, lambda: None), labeller,
                                               "random", trajectory_seed(seed, index) if index == 0 else None,
                                               interventions)
            interventions = trajectory.info["interventions_total"]
            store.append(run_id, index, trajectory)
        progress(f"collected {random_trajectories} random trajectories")
        trained = train_agent(config, store, run_id, updates, np.random.default_rng([seed, 1]), device, progress)
        engine.dispose()
    start_seeds = [10_000 + 100 * seed + number for number in range(starts)]
    outcomes = evaluate(config, trained, env, labeller, actors, start_seeds, device, progress)
    env.close()
    return {"kitchen": kitchen, "target": target, "seed": seed, "preset": preset, "method": method,
            "random_trajectories": random_trajectories, "updates": updates,
            "outcomes": [dataclasses.asdict(outcome) for outcome in outcomes]}


def probe_run(run: Path, starts: int, actors: Sequence[str], data_dir: Path,
              progress: Callable[[str], None] = lambda message: None, segmenter: Any = None) -> dict[str, Any]:
    """The actors from the networks a stored run trained (``run``: its ``runs/<id>`` directory, whose last
    checkpoint is loaded; ``data_dir`` the lab whose segmenter labels), from fresh start states of its own seed:
    the planners compared on the model a whole run trained rather than on one trained on random play."""
    from core.change import change_images
    from core.change.checkpoints import load_segmenter
    from core.explore import ExploreConfig
    from core.explore.agent import ExplorationAgent
    from core.explore.checkpoint import load_checkpoint
    from core.kitchen import AlanKitchenEnv
    from core.runtime import configure_threads, select_device

    payload = load_checkpoint(run)
    if payload is None:
        raise SystemExit(f"{run}: no checkpoint (a run directory is DATA/runs/<id>)")
    config = ExploreConfig.from_dict(payload["config"])
    configure_threads()
    device = select_device(config.device)
    torch.manual_seed(config.seed)
    trained = ExplorationAgent(config, device)
    trained.load_training_state(payload["agent"])
    segmenter = segmenter or load_segmenter(data_dir, device=device)

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    env = AlanKitchenEnv(kitchen=config.kitchen, target=config.target, image_size=config.env.image_size,
                         episode_length=config.env.episode_length, reset_mode=config.env.reset_mode,
                         controller=config.env.controller)
    progress(f"{run}: {config.method} on {config.kitchen}/{config.target}, seed {config.seed}, "
             f"{payload['updates']} updates, {payload['stored']} stored")
    start_seeds = [10_000 + 100 * config.seed + number for number in range(starts)]
    outcomes = evaluate(config, trained, env, labeller, actors, start_seeds, device, progress)
    env.close()
    return {"kitchen": config.kitchen, "target": config.target, "seed": config.seed, "preset": config.preset,
            "method": config.method, "run": str(run), "updates": int(payload["updates"]),
            "outcomes": [dataclasses.asdict(outcome) for outcome in outcomes]}


def summarise(result: dict[str, Any]) -> dict[str, dict[str, float]]:
    """Per actor: mean target motion, successes, mean Σc, seconds per trajectory."""
    table: dict[str, dict[str, float]] = {}
    for name in dict.fromkeys(row["actor"] for row in result["outcomes"]):
        rows = [row for row in result["outcomes"] if row["actor"] == name]
        spreads = sorted({key for row in rows for key in row["metrics"] if key.startswith("plan/spread_")})
        table[name] = {**{key: float(np.mean([row["metrics"][key] for row in rows])) for key in spreads},
                       "motion": float(np.mean([row["motion"] for row in rows])),
                       "successes": float(sum(row["success"] for row in rows)),
                       "change_sum": float(np.mean([row["change_sum"] for row in rows])),
                       "seconds": float(np.mean([row["seconds"] for row in rows])), "trajectories": len(rows),
                       **{key: float(np.nanmean([row["commands"][key] for row in rows]))
                          for key in ("translation_mean", "saturated", "lag1")}}
    return table


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--setting", default="kitchen1/cabinet", help="kitchen/target")
    parser.add_argument("--seed", type=int, default=10)
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--method", default="alan")
    parser.add_argument("--random-trajectories", type=int, default=25)
    parser.add_argument("--updates", type=int, default=300)
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--actors", nargs="+", default=["random", "policy", *VARIANTS])
    parser.add_argument("--override", default="{}", help="JSON overrides of the resolved config")
    parser.add_argument("--from-run", type=Path, default=None, metavar="DATA/runs/ID",
                        help="act with the networks this stored run trained (its last checkpoint) instead of "
                        "collecting and training; --setting, --seed, --preset, --method and the training options "
                        "then come from the run")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    unknown = [name for name in args.actors if name not in ("random", "policy", *VARIANTS, *PLANNER_VARIANTS)]
    if unknown:
        parser.error(f"unknown actors {unknown}: random, policy, {', '.join([*VARIANTS, *PLANNER_VARIANTS])}")
    kitchen, target = args.setting.split("/")
    from server.settings import Settings

    def report(message: str) -> None:
        print(message, file=sys.stderr, flush=True)

    if args.from_run is not None:
        result = probe_run(args.from_run, args.starts, args.actors, Settings.from_env().data_dir, progress=report)
        args.setting = f"{result['kitchen']}/{result['target']}"
    else:
        result = probe(kitchen, target, args.seed, args.random_trajectories, args.updates, args.starts, args.actors,
                       Settings.from_env().data_dir, args.preset, args.method, overrides=json.loads(args.override),
                       progress=report)
    result["summary"] = summarise(result)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        print()
    else:
        for name, row in result["summary"].items():
            print(f"{args.setting} {name}: {row}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
