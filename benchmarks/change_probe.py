"""What f_c sees of an interaction: summed change of expert successes against random trajectories, per target.

Run: ``MUJOCO_GL=egl .venv/bin/python -m benchmarks.change_probe --targets kitchen1/knife --json``.
Each trajectory starts from a fresh kitchen (``reset(seed)``) at the visual prior and is labelled
three ways: c_t = f_c(x_t, x_0) with the lab's segmenter (what exploration optimises), f_c with the
simulator's robot masks (isolates segmenter errors) and the simulator's truth (``truth_cells``).
Random trajectories are split by whether the target moved (a push, a nudge) or nothing moved (every
changed cell is then a false positive). The question it answers: does the label the planners
maximise rank a success above a push?
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from core.change.checkpoints import load_segmenter
from core.change.episodes import _record
from core.change.ground_truth import Episode, TruthConfig, changed_objects, truth_cells
from core.change.metric import ChangeConfig, change_images
from core.kitchen import AlanKitchenEnv, layout
from core.kitchen.experts import expert_policy
from server.settings import Settings


@dataclass
class Group:
    """Summed change per trajectory of one kind, under the three labels."""

    trajectories: int = 0
    learned: list[float] = field(default_factory=list)
    true_masks: list[float] = field(default_factory=list)
    truth: list[float] = field(default_factory=list)
    motion: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, float]:
        def mean(values: list[float]) -> float:
            return float(np.mean(values)) if values else float("nan")

        return {"trajectories": self.trajectories, "learned": mean(self.learned), "true_masks": mean(self.true_masks),
                "truth": mean(self.truth), "motion": mean(self.motion)}


def _episode(env: AlanKitchenEnv, seed: int, expert: bool, rng: np.random.Generator) -> tuple[Episode, bool]:
    observation, info = env.reset(seed=seed)
    policy = expert_policy(env) if expert else None
    frames: list[np.ndarray] = []
    segmentation: list[np.ndarray] = []
    states: dict[str, list[np.ndarray]] = {label: [] for label in env.objects.labels}
    _record(env, frames, segmentation, states)
    for _ in range(env.episode_length):
        action = np.asarray(policy(observation, info), np.float32) if policy else rng.uniform(-1, 1, 7).astype(np.float32)
        observation, _, _, _, info = env.step(action)
        _record(env, frames, segmentation, states)
    episode = Episode(kind="expert", kitchen=env.kitchen, target=env.target, frames=np.stack(frames),
                      segmentation=np.stack(segmentation), robot_geoms=np.asarray(env.objects.robot_geoms),
                      object_geoms={label: np.asarray(env.objects.geoms[label]) for label in env.objects.labels},
                      object_states={label: np.stack(values) for label, values in states.items()},
                      kinds={label: layout.OBJECTS[label].kind for label in env.objects.labels})
    return episode, bool(info["events"]["success"])


def _motion(episode: Episode, target: str) -> float:
    states = episode.object_states[target]
    if episode.kinds[target] in ("hinge", "slide"):
        return float(np.abs(states[:, 0] - states[0, 0]).max())
    return float(np.linalg.norm(states[:, :3] - states[0, :3], axis=-1).max())


def probe(kitchen: str, target: str, experts: int, randoms: int, seed: int, config: ChangeConfig,
          data_dir: Path) -> dict[str, dict]:
    env = AlanKitchenEnv(kitchen, target, image_size=128, episode_length=20)
    segmenter = load_segmenter(data_dir)
    rng = np.random.default_rng(seed)
    groups = {"expert_success": Group(), "random_success": Group(), "random_target_moved": Group(),
              "random_nothing_moved": Group(), "random_other_moved": Group()}
    truth_config = TruthConfig()
    runs = [(True, seed + number) for number in range(experts)] + [(False, seed + 500 + n) for n in range(randoms)]
    for expert, episode_seed in runs:
        episode, success = _episode(env, episode_seed, expert, rng)
        changed = changed_objects(episode, truth_config)
        column = list(episode.object_states).index(target)
        if expert:
            if not success:
                continue
            name = "expert_success"
        elif success:
            name = "random_success"
        elif changed[:, column].any():
            name = "random_target_moved"
        elif changed.any():
            name = "random_other_moved"
        else:
            name = "random_nothing_moved"
        group = groups[name]
        group.trajectories += 1
        group.learned.append(float(change_images(episode.frames, segmenter, config).sum()))
        group.true_masks.append(float(change_images(episode.frames, segmenter, config,
                                                    robot_masks=episode.robot_masks).sum()))
        group.truth.append(float(truth_cells(episode, truth_config).sum()))
        group.motion.append(_motion(episode, target))
    env.close()
    return {name: group.summary() for name, group in groups.items()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", nargs="+", default=["kitchen1/cabinet", "kitchen1/knife", "kitchen2/fridge"])
    parser.add_argument("--experts", type=int, default=8)
    parser.add_argument("--randoms", type=int, default=24)
    parser.add_argument("--seed", type=int, default=20)
    parser.add_argument("--opening-size", type=int, default=None, help="override ChangeConfig.opening_size")
    parser.add_argument("--robot-dilation", type=int, default=None, help="override ChangeConfig.robot_dilation")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    overrides = {name: value for name, value in (("opening_size", args.opening_size),
                                                 ("robot_dilation", args.robot_dilation)) if value is not None}
    config = ChangeConfig(**overrides)
    result = {"change_config": asdict(config), "settings": {}}
    for setting in args.targets:
        kitchen, target = setting.split("/")
        rows = probe(kitchen, target, args.experts, args.randoms, args.seed, config, Settings.from_env().data_dir)
        result["settings"][setting] = rows
        if not args.json:
            for name, row in rows.items():
                print(f"{setting} {name}: {row}", flush=True)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
