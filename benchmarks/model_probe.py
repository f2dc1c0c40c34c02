"""Does the world model's change head generalise? Train on one seed's random play, test on another's.

ALAN's planner ranks action sequences by the change the world model imagines. In the evaluation grid's
first runs the final models predicted their *own* training trajectories' change well (correlation of
imagined against realised Σc 0.80 and 0.99) and other runs' trajectories not at all (−0.1 to 0.3),
even when filtering the frames (``benchmarks/change_prediction.py``, docs/science.md). This probe
measures that gap on development seeds only, as a learning curve, for world-model variants:

- train: ``--train`` random trajectories of the exploration protocol (continual play) from ``--train-seed``;
- test: ``--test-random`` random trajectories and ``--test-expert`` scripted-expert trajectories with
  Gaussian action noise (scales 0, 0.3, 0.6 in turn, so the interactions vary) from ``--test-seed``;
- every ``--eval-every`` updates: Spearman and Pearson correlations over test trajectories of the
  imagined (open-loop from x_0, the planner's view) and filtered change against the realised Σ_t c_t,
  and the same on the training trajectories (the in-sample figure).

Variants (``--variants``): ``base`` (the paper preset's world model), ``shift`` (random-shift augmentation
of the frames, ±``SHIFT`` px replicate-padded, one shift per sequence, as DrQ and TD-MPC2 train their
encoders; the change targets are left as they are), ``obs64`` (the encoder sees 64² frames), ``patch``
(128² through the 8x8 / 4 stem, ``WorldModelConfig.stem``), ``start`` (the change head reads s_0 beside s_t,
``WorldModelConfig.change_from_start``).

    MUJOCO_GL=egl python -m benchmarks.model_probe --setting kitchen1/cabinet --json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from benchmarks.change_prediction import evaluate

SHIFT = 4
VARIANTS = ("base", "shift", "obs64", "patch", "start")


class NoisyExpert:
    """The scripted expert of the target, its actions perturbed by N(0, noise²) and clipped."""

    def __init__(self, env: Any, noise: float, rng: np.random.Generator) -> None:
        self.env, self.noise, self.rng = env, noise, rng
        self.policy: Callable | None = None

    def begin(self, observation: np.ndarray, info: dict[str, Any]) -> None:
        from core.kitchen.experts import expert_policy

        self.policy = expert_policy(self.env)

    def act(self, observation: np.ndarray, info: dict[str, Any]) -> tuple[np.ndarray, float | None]:
        assert self.policy is not None
        action = np.asarray(self.policy(observation, info), dtype=np.float32)
        action = action + self.noise * self.rng.standard_normal(action.shape).astype(np.float32)
        return np.clip(action, -1.0, 1.0), None

    def metrics(self) -> dict[str, float]:
        return {}


def collect(env: Any, labeller: Callable, seed: int, random: int, expert: int = 0) -> list[Any]:
    from core.explore.loop import trajectory_seed
    from core.explore.rollout import RandomActor, collect_trajectory

    trajectories = []
    for index in range(random):
        rng = np.random.default_rng(np.random.SeedSequence([seed, index, 7]))
        trajectory, _ = collect_trajectory(env, RandomActor(7, rng, lambda: None), labeller, "random",
                                           trajectory_seed(seed, index) if index == 0 else None)
        trajectories.append(trajectory)
    for index in range(expert):
        rng = np.random.default_rng(np.random.SeedSequence([seed, index, 11]))
        actor = NoisyExpert(env, (0.0, 0.3, 0.6)[index % 3], rng)
        trajectory, _ = collect_trajectory(env, actor, labeller, "explore", seed=20_000 + 100 * seed + index)
        trajectories.append(trajectory)
    return trajectories


def shifted(frames: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """frames (L+1, B, H, W, 3) uint8, each sequence translated by one random (dy, dx) in ±SHIFT px."""
    steps, batch, height, width, _ = frames.shape
    images = frames.permute(1, 0, 4, 2, 3).reshape(batch, steps * 3, height, width).float()
    padded = F.pad(images, (SHIFT, SHIFT, SHIFT, SHIFT), mode="replicate")
    offsets = torch.randint(0, 2 * SHIFT + 1, (batch, 2), generator=generator)
    out = torch.stack([padded[b, :, dy:dy + height, dx:dx + width] for b, (dy, dx) in enumerate(offsets.tolist())])
    return out.reshape(batch, steps, 3, height, width).permute(1, 0, 3, 4, 2).round().to(torch.uint8).contiguous()


def sample(trajectories: list[Any], batch: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
    picks = rng.integers(len(trajectories), size=batch)
    chosen = [trajectories[pick] for pick in picks]
    return {"frames": torch.from_numpy(np.stack([t.frames for t in chosen], 1)),
            "actions": torch.from_numpy(np.stack([t.actions for t in chosen], 1)).float(),
            "change": torch.from_numpy(np.stack([t.change for t in chosen], 1).astype(np.float32))}


def probe(setting: str, train_seed: int, test_seed: int, train: int, test_random: int, test_expert: int,
          updates: int, eval_every: int, variants: list[str], data_dir: Any,
          progress: Callable[[str], None] = lambda message: None) -> dict[str, Any]:
    from core.change import change_images
    from core.change.checkpoints import load_segmenter
    from core.explore import resolve
    from core.kitchen import AlanKitchenEnv
    from core.models import WorldModel
    from core.runtime import configure_threads

    kitchen, target = setting.split("/")
    config = resolve("paper", kitchen=kitchen, target=target, seed=train_seed)
    configure_threads()
    segmenter = load_segmenter(data_dir, device="cpu")

    def labeller(frames: np.ndarray) -> np.ndarray:
        return change_images(frames, segmenter, config.change, reference="first")

    env = AlanKitchenEnv(kitchen=kitchen, target=target, image_size=config.env.image_size,
                         episode_length=config.env.episode_length, reset_mode=config.env.reset_mode,
                         controller=config.env.controller)
    began = time.perf_counter()
    train_set = collect(env, labeller, train_seed, train)
    test_set = collect(env, labeller, test_seed, test_random, test_expert)
    env.close()
    motion = [float(t.change_sum.sum()) for t in test_set]
    progress(f"collected {len(train_set)} + {len(test_set)} trajectories in {time.perf_counter() - began:.0f} s; "
             f"test Σc mean {np.mean(motion):.1f}, successes {sum(bool(t.success) for t in test_set)}")
    results: dict[str, Any] = {"setting": setting, "train_seed": train_seed, "test_seed": test_seed,
                               "train": train, "test_random": test_random, "test_expert": test_expert,
                               "test_successes": int(sum(bool(t.success) for t in test_set)), "variants": {}}
    for variant in variants:
        torch.manual_seed(train_seed)
        model_config = config.world_model
        if variant == "obs64":
            model_config = dataclasses.replace(model_config, obs_size=64)
        if variant == "patch":
            model_config = dataclasses.replace(model_config, stem="patch")
        if variant == "start":
            model_config = dataclasses.replace(model_config, change_from_start=True)
        model = WorldModel(model_config, "cpu")
        rng = np.random.default_rng([train_seed, 1])
        generator = torch.Generator().manual_seed(train_seed)
        curve = []
        started = time.perf_counter()
        for update in range(1, updates + 1):
            batch = sample(train_set, config.schedule.batch_size, rng)
            if variant == "shift":
                batch["frames"] = shifted(batch["frames"], generator)
            model.train()
            model.update(batch)
            if update % eval_every == 0 or update == updates:
                model.eval()
                test, train_fit = evaluate(model, test_set), evaluate(model, train_set[:50])
                curve.append({"updates": update, "test": test, "train": train_fit,
                              "seconds": time.perf_counter() - started})
                progress(f"{variant} {update}: test imagined spearman {test['imagined']['spearman']:.2f} "
                         f"filtered {test['filtered']['spearman']:.2f}; train imagined "
                         f"{train_fit['imagined']['spearman']:.2f}")
        results["variants"][variant] = curve
    return results


def main(argv: list[str] | None = None) -> int:
    from pathlib import Path

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--setting", default="kitchen1/cabinet")
    parser.add_argument("--train-seed", type=int, default=10)
    parser.add_argument("--test-seed", type=int, default=11)
    parser.add_argument("--train", type=int, default=100)
    parser.add_argument("--test-random", type=int, default=30)
    parser.add_argument("--test-expert", type=int, default=24)
    parser.add_argument("--updates", type=int, default=600)
    parser.add_argument("--eval-every", type=int, default=200)
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=VARIANTS)
    parser.add_argument("--data", type=Path, default=Path("data"), help="a data directory with the lab's segmenter")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    result = probe(args.setting, args.train_seed, args.test_seed, args.train, args.test_random, args.test_expert,
                   args.updates, args.eval_every, args.variants, args.data,
                   progress=lambda message: print(message, file=sys.stderr, flush=True))
    print(json.dumps(result) if args.json else json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
