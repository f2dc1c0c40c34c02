"""Which goal features rank an object's successes first, on candidate sets that no method made (docs/science.md §37).

For each object and probe seed a candidate set is collected from seeded ``prior`` resets (the objects at rest): the
lab's random actor (uniform actions) and the scripted expert with Gaussian noise on every action dimension, so that
some trajectories reach the goal and some fail near it. Each is judged by the oracle as the lab judges a trajectory.
The goal is captured as ``alan reproduce`` captures it; every set is ranked for it by Eq. (gc-policy) under each
feature space, as ``core.goals.reach.retrieve_for_goal`` ranks a run (the goal measured against the seeded reset the
first trial starts from). ``change@S`` is φ = ``change`` with f_c pooled to an S×S image (``ChangeConfig.change_size``;
the lab's is 32), everything else of f_c the lab's default; ``change@S:own`` measures the goal against each candidate
trajectory's own first frame instead (§38), ``change@S:rest`` every candidate frame against the trial's start frame
as the goal is (§38b). With ``--continual`` a set is collected as exploration collects, in one
kitchen whose objects stay as the last trajectory left them (§38), in a seeded random order of its kinds.

    python -m benchmarks.goal_probe kitchen1/knife kitchen1/cabinet kitchen2/fridge kitchen2/shelf \
        --seeds 20 21 22 --features change@32 change@64 change@128 pixels --out docs/results/goal_probe37.csv
    python -m benchmarks.goal_probe kitchen1/knife --seeds 20 21 22 --open 10 --continual \
        --features change@32 change@32:own pixels --json

One row per (object, seed, feature space): trajectories, oracle successes among them, the best rank of a success
(1 = retrieved first), every success's rank, whether a success is in the top two (``hit``: reaching executes the top
two), how far the target lay from rest at each success's start (in rank order; 0 from a fresh reset), and the top two
as (index, kind, success, matched step, target motion, start offset).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.what_moved import write_rows, write_table

ACTION_DIM = 7
"""The kitchen's action: 6-DOF end-effector motion and the gripper, each in [-1, 1]."""
COLUMNS = ("kitchen", "target", "seed", "features", "continual", "trajectories", "successes", "best_success_rank",
           "hit", "success_ranks", "success_offsets", "top1", "top2")


class NoisyExpert:
    """The scripted expert for the env's target with N(0, ``noise``²) added to every action dimension; with
    ``grasp=False`` its gripper is held open throughout (it reaches the part and moves as if holding it, so it pushes
    or drags what it would have carried: a near miss made the same way for every object)."""

    def __init__(self, env: Any, noise: float, rng: np.random.Generator, grasp: bool = True) -> None:
        self.env, self.noise, self.rng, self.grasp = env, noise, rng, grasp
        self.policy: Any = None

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        from core.kitchen.experts import expert_policy

        self.policy = expert_policy(self.env)  # from the state right after the reset

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        action = np.asarray(self.policy(observation, info), dtype=np.float32)
        action = action + self.rng.normal(0.0, self.noise, size=action.shape).astype(np.float32)
        if not self.grasp:
            action[-1] = -1.0  # the gripper command: open
        return action, None

    def metrics(self) -> dict[str, float]:
        return {}


def reset_seed(seed: int, kind: int, index: int) -> int:
    """The reset seed of one candidate trajectory (fixed by the probe seed, its kind and its number)."""
    return int(np.random.SeedSequence([seed, kind, index, 37]).generate_state(1)[0])


KINDS = {0: "random", 1: "noisy_expert", 3: "open_expert"}
"""Candidate kinds by their reset-seed key (2 is the goal's start frame, 4 a continual set's order and first reset)."""


def candidate_set(kitchen: str, target: str, seed: int, random: int, noisy: int, noise: float, image_size: int,
                  labeller: Any, open_hand: int = 0, continual: bool = False) -> list[Any]:
    """``random`` random-actor, ``noisy`` noisy-expert and ``open_hand`` open-gripper noisy-expert trajectories, each
    from its own seeded reset; ``continual``: in a seeded random order, one seeded reset first and then the lab's
    reset between trajectories (only the arm; the objects stay as the last one left them, as exploration plays)."""
    from core.explore.rollout import RandomActor, collect_trajectory
    from core.kitchen import AlanKitchenEnv

    plan = [(kind, index) for kind, count in ((0, random), (1, noisy), (3, open_hand)) for index in range(count)]
    if continual:
        plan = [plan[i] for i in np.random.default_rng(reset_seed(seed, 4, 0)).permutation(len(plan))]
    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=image_size, reset_mode="prior")
    trajectories = []
    try:
        for number, (kind, index) in enumerate(plan):
            rng = np.random.default_rng(reset_seed(seed, kind, index))
            actor: Any = (RandomActor(ACTION_DIM, rng, lambda: None) if kind == 0
                          else NoisyExpert(env, noise, rng, grasp=kind == 1))
            start_seed = (reset_seed(seed, 4, 0) if number == 0 else None) if continual else reset_seed(seed, kind, index)
            trajectory, _ = collect_trajectory(env, actor, labeller, "explore", seed=start_seed)
            trajectory.info["probe_kind"] = KINDS[kind]
            trajectories.append(trajectory)
    finally:
        env.close()
    return trajectories


def feature_space(name: str, segmenter: Any) -> Any:
    """``change@S`` (φ = change with f_c pooled to S×S) or a registered extractor needing no run (``pixels``)."""
    import torch

    from core.change import ChangeConfig, change_images
    from core.goals.extractor import ExtractorContext
    from core.goals.features import ChangeFeatures, make_extractor

    if name.startswith("change@"):
        config = dataclasses.replace(ChangeConfig(), change_size=int(name.split("@", 1)[1].split(":", 1)[0]))
        return ChangeFeatures(lambda frames: change_images(frames, segmenter, config, reference="first"))
    return make_extractor(name, ExtractorContext(kitchen="", data_dir=Path("."), device=torch.device("cpu")))


def probe_rows(kitchen: str, target: str, seed: int, features: list[str], *, random: int = 40, noisy: int = 10,
               noise: float = 0.3, image_size: int = 128, segmenter: Any = None, open_hand: int = 0,
               continual: bool = False) -> list[dict[str, Any]]:
    """One row per feature space for one (object, probe seed)."""
    from benchmarks.goal_retrieval import captured_goal, describe, start_offset
    from core.change import change_images
    from core.goals.extractor import embed_goal
    from core.goals.knn import rank_trajectories
    from core.kitchen import AlanKitchenEnv

    referenced = [name for name in features if ":" in name]
    if any(not name.startswith("change@") or name.split(":", 1)[1] not in ("own", "rest") for name in referenced):
        raise SystemExit(f"only change@S measures against a start frame, :own or :rest: {referenced}")
    if segmenter is None:
        from core.change.checkpoints import SHIPPED_CHECKPOINT, read_segmenter

        segmenter = read_segmenter(SHIPPED_CHECKPOINT)[0]
    trajectories = candidate_set(kitchen, target, seed, random, noisy, noise, image_size,
                                 lambda frames: change_images(frames, segmenter, reference="first"), open_hand,
                                 continual)
    goal = captured_goal(kitchen, target, image_size)
    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=image_size, reset_mode="prior")
    try:
        start, info = env.reset(seed=reset_seed(seed, 2, 0))
        start, rest = np.asarray(start).copy(), np.asarray(info["object_state"]).copy()  # every seeded reset's objects
    finally:
        env.close()
    successes = [trajectory.success for trajectory in trajectories]
    offsets = [start_offset(kitchen, target, rest, trajectory) for trajectory in trajectories]
    rows, embedded = [], {}
    for name in features:
        extractor = feature_space(name, segmenter)
        base, _, reference = name.partition(":")
        if reference == "rest":  # each frame against the trial's start: embed measures against the first frame given
            embeddings = [extractor.embed(np.concatenate([start[None], trajectory.frames]))[1:]
                          for trajectory in trajectories]
        else:  # against each trajectory's first frame; :own differs only in the goal's reference
            if base not in embedded:
                embedded[base] = [extractor.embed(trajectory.frames) for trajectory in trajectories]
            embeddings = embedded[base]
        goal_embedding = (np.stack([extractor.embed_goal(goal.image, trajectory.frames[0]) for trajectory in trajectories])
                          if reference == "own" else embed_goal(extractor, goal.image, lambda: start))
        ranked = rank_trajectories(goal_embedding, embeddings)
        ranks = [rank + 1 for rank, match in enumerate(ranked) if successes[match.trajectory]]
        tops = [describe(kitchen, target, (match.trajectory, trajectories[match.trajectory]), match.step, rest,
                         trajectories[match.trajectory].info["probe_kind"]) for match in ranked[:2]]
        rows.append({"kitchen": kitchen, "target": target, "seed": seed, "features": name, "continual": int(continual),
                     "trajectories": len(trajectories), "successes": sum(successes),
                     "best_success_rank": ranks[0] if ranks else "", "hit": int(bool(ranks) and ranks[0] <= 2),
                     "success_ranks": " ".join(map(str, ranks)),
                     "success_offsets": " ".join(f"{offsets[match.trajectory]:.3f}" for match in ranked
                                                 if successes[match.trajectory]),
                     "top1": tops[0], "top2": tops[1]})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("objects", nargs="+", help="KITCHEN/TARGET, e.g. kitchen1/knife")
    parser.add_argument("--seeds", type=int, nargs="+", default=[20, 21, 22], help="probe seeds (never 0-2)")
    parser.add_argument("--features", nargs="+", default=["change@32", "change@64", "change@128", "pixels"])
    parser.add_argument("--random", type=int, default=40, help="random-actor trajectories per set")
    parser.add_argument("--noisy", type=int, default=10, help="noisy-expert trajectories per set")
    parser.add_argument("--open", type=int, default=0, dest="open_hand",
                        help="open-gripper noisy-expert trajectories per set (near misses: §37's second probe)")
    parser.add_argument("--continual", action="store_true",
                        help="collect each set in continual play, as exploration does (§38)")
    parser.add_argument("--noise", type=float, default=0.3, help="the expert's action noise (std)")
    parser.add_argument("--size", type=int, default=128, help="image size (the paper preset's 128)")
    parser.add_argument("--out", type=Path, default=None, help="write the CSV here (default: print it)")
    parser.add_argument("--json", action="store_true", help="print one JSON object per row instead of a CSV")
    args = parser.parse_args(argv)
    pairs = [item.split("/", 1) for item in args.objects]
    if any(len(pair) != 2 for pair in pairs):
        raise SystemExit("objects are KITCHEN/TARGET, e.g. kitchen1/knife")
    rows = []
    for kitchen, target in pairs:
        for seed in args.seeds:
            rows.extend(probe_rows(kitchen, target, seed, args.features, random=args.random, noisy=args.noisy,
                                   noise=args.noise, image_size=args.size, open_hand=args.open_hand,
                                   continual=args.continual))
            if args.json:
                for row in rows[-len(args.features):]:
                    print(json.dumps(row), flush=True)
    if not args.json:
        write_rows(rows, args.out, lambda rows, handle: write_table(rows, handle, COLUMNS, 3))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
