"""Random-action statistics per kitchen setting: oracle successes, arm-object contact, reach and object motion.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.science --trajectories 30 --json``. Trajectories
follow the exploration loop's protocol (reset to the visual prior between trajectories, objects stay as
the last trajectory left them, automatic interventions) with uniform random actions in [-1, 1], stepped
with ``AlanKitchenEnv.advance`` (no rendering).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, replace

import numpy as np

from core.kitchen import KITCHENS, AlanKitchenEnv
from core.kitchen.controller import ControllerConfig


@dataclass(frozen=True)
class SettingStats:
    """What uniform random actions achieved in one setting over ``trajectories`` trajectories."""

    kitchen: str
    target: str
    trajectories: int
    successes: int
    events: dict[str, int]
    contact_trajectories: int  # trajectories in which the arm touched the target object after some step
    median_closest: float  # median over trajectories of the closest end-effector approach to the prior part (m)
    median_motion: float  # median over trajectories of the target's largest state change from its start
    start_distance: float  # mean distance from the reset end effector to the prior part (m)
    interventions: int
    median_hold: float  # median over trajectories of the longest run of steps closed while touching the target


def measure(kitchen: str, target: str, trajectories: int, seed: int = 0, episode_length: int = 20,
            gripper_bias: float = 0.0, gripper_deadband: float | None = None) -> SettingStats:
    """Roll ``trajectories`` random trajectories in one setting and summarise them; ``gripper_deadband``
    overrides the controller's (``ControllerConfig.gripper_deadband``)."""
    controller = ControllerConfig()
    if gripper_deadband is not None:
        controller = replace(controller, gripper_deadband=gripper_deadband)
    env = AlanKitchenEnv(kitchen, target, image_size=64, episode_length=episode_length, controller=controller)
    rng = np.random.default_rng(seed)
    successes, contacts, closest, motions, starts, holds = 0, 0, [], [], [], []
    events: dict[str, int] = {}
    env.reset(seed=seed)
    for episode in range(trajectories):
        if episode:
            env.reset()
        start = env.objects.split(env.objects.object_state(env.data))[target].copy()
        starts.append(float(np.linalg.norm(env.ee_position() - env.part_position(target))))
        touched, near, moved = False, starts[-1], 0.0
        hold = longest_hold = 0
        info = {}
        for _ in range(episode_length):
            action = rng.uniform(-1.0, 1.0, size=7)
            action[6] = np.clip(action[6] + gripper_bias, -1.0, 1.0)
            info = env.advance(action)
            touching = env.objects.in_contact(env.data, target)
            touched = touched or touching
            hold = hold + 1 if touching and env.gripper_is_closed else 0
            longest_hold = max(longest_hold, hold)
            near = min(near, float(np.linalg.norm(env.ee_position() - env.part_position(target))))
            moved = max(moved, env.objects.motion(target, start, env.objects.split(info["object_state"])[target]))
        if info["events"]["success"]:
            successes += 1
            events[info["events"]["event"]] = events.get(info["events"]["event"], 0) + 1
        contacts += int(touched)
        holds.append(longest_hold)
        closest.append(near)
        motions.append(moved)
    return SettingStats(kitchen, target, trajectories, successes, events, contacts, float(np.median(closest)),
                        float(np.median(motions)), float(np.mean(starts)), int(env.interventions),
                        float(np.median(holds)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--setting", action="append", help="kitchen/target (repeatable; default: all six)")
    parser.add_argument("--gripper-bias", type=float, default=0.0, help="added to the random gripper command")
    parser.add_argument("--gripper-deadband", type=float, default=None,
                        help="override ControllerConfig.gripper_deadband (0: a_6 > 0 closes each step)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    settings = [tuple(s.split("/")) for s in args.setting] if args.setting else [
        (kitchen, target) for kitchen, targets in KITCHENS.items() for target in targets]
    rows = []
    for kitchen, target in settings:
        stats = measure(kitchen, target, args.trajectories, args.seed, gripper_bias=args.gripper_bias,
                        gripper_deadband=args.gripper_deadband)
        rows.append(asdict(stats))
        if not args.json:
            print(f"{kitchen}/{target}: {stats.successes}/{stats.trajectories} successes {stats.events}, "
                  f"contact {stats.contact_trajectories}, start {stats.start_distance:.3f} m, "
                  f"closest {stats.median_closest:.3f} m, motion {stats.median_motion:.3f}, "
                  f"hold {stats.median_hold:.0f}, interventions {stats.interventions}", flush=True)
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
