"""World-model update and CEM planning speed on synthetic batches of the lab's shapes."""

from __future__ import annotations

import statistics
import time
from typing import Any

import torch

from core.models import ChangeEnsemble, EnsembleConfig, LatentEnsemble, WorldModel, WorldModelConfig
from core.planning import CEMConfig, Precision, alan, latent_disagreement, plan


def _median_ms(function, repeats: int, warmup: int = 1) -> tuple[float, float]:
    """(median wall ms, median process CPU ms) of ``function``; CPU time is the figure that holds up on a
    machine shared with other jobs (at one torch thread it equals the wall time of an idle machine)."""
    for _ in range(warmup):
        function()
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        function()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return 1000.0 * statistics.median(walls), 1000.0 * statistics.median(cpus)


def synthetic_batch(config: WorldModelConfig, batch: int, length: int, image_size: int = 128,
                    seed: int = 0) -> dict[str, torch.Tensor]:
    """A time-major batch with the stored shapes: frames (L+1, B, S, S, 3) uint8 at the env's size."""
    generator = torch.Generator().manual_seed(seed)
    size = config.change_size
    return {
        "frames": torch.randint(0, 256, (length + 1, batch, image_size, image_size, 3), dtype=torch.uint8,
                                generator=generator),
        "actions": torch.rand(length, batch, config.action_dim, generator=generator) * 2 - 1,
        "change": (torch.rand(length + 1, batch, size, size, generator=generator) > 0.9).float(),
    }


def measure_world_model(config: WorldModelConfig, batch: int = 16, length: int = 20, repeats: int = 3,
                        device: str = "cpu", image_size: int = 128) -> dict[str, float]:
    """Median time of one world-model optimiser step at batch x length on frames of ``image_size``."""
    model = WorldModel(config, device)
    data = {key: value.to(device) for key, value in synthetic_batch(config, batch, length, image_size).items()}
    update_ms, update_cpu_ms = _median_ms(lambda: model.update(data), repeats)
    return {"wm_update_ms": update_ms, "wm_update_cpu_ms": update_cpu_ms,
            "wm_samples_per_s": batch * (length + 1) / (update_ms / 1000.0),
            "wm_parameters": float(sum(p.numel() for p in model.parameters()))}


def measure_cem(config: WorldModelConfig, cem: CEMConfig = CEMConfig(), ensemble: EnsembleConfig = EnsembleConfig(),
                objective: str = "alan", repeats: int = 3, device: str = "cpu") -> dict[str, float]:
    """Median time to plan one action with the ALAN (or LEXA) objective: the default budget is
    512 candidates x horizon 10 x 4 iterations with 5 ensemble members."""
    model = WorldModel(config, device).eval()
    start = model.initial(1)
    precision = Precision.of(cem)
    if objective == "alan":
        # The start is its own trajectory's s_0, which a change head with change_from_start reads (paper, small).
        score_fn = alan(model, ChangeEnsemble(ensemble, config, device).eval(), start, precision=precision,
                        origin=start)
    else:
        score_fn = latent_disagreement(model, LatentEnsemble(ensemble, config, device).eval(), start,
                                       precision=precision)
    mean = torch.zeros(cem.horizon, config.action_dim, device=device)
    generator = torch.Generator(device=device).manual_seed(0)
    with torch.inference_mode():
        started = time.perf_counter()
        plan(score_fn, cem, mean, generator=generator)  # warm-up, and the compile when compiling
        first_s = time.perf_counter() - started
        ms, cpu_ms = _median_ms(lambda: plan(score_fn, cem, mean, generator=generator), repeats, warmup=0)
    return {"cem_ms_per_action": ms, "cem_cpu_ms_per_action": cpu_ms, "cem_evaluations": float(cem.evaluations),
            "cem_bfloat16": float(precision.bfloat16), "cem_compiled": float(precision.compile),
            "cem_first_plan_s": first_s}


def measure_choices(repeats: int = 3, batch: int = 16, length: int = 20) -> dict[str, float]:
    """The design choices behind the default sizes, each measured against its alternative (CPU ms)."""
    import dataclasses

    import torch.nn.functional as F

    from core.models.networks import ImageEncoder, image_to_input

    figures: dict[str, float] = {}
    frames = synthetic_batch(WorldModelConfig(), batch, length)["frames"].reshape(-1, 128, 128, 3)

    # Resizing 128² frames to 64²: antialiased bilinear on uint8 (used) vs float conversion + area.
    figures["resize_uint8_bilinear_ms"] = _median_ms(lambda: image_to_input(frames, 64), repeats)[1]
    figures["resize_float_area_ms"] = _median_ms(lambda: F.interpolate(
        frames.permute(0, 3, 1, 2).float(), size=(64, 64), mode="area"), repeats)[1]

    # Encoder forward + backward at 64²: channels-last (used) vs contiguous NCHW.
    images = image_to_input(frames, 64)
    for layout, memory_format in (("channels_last", torch.channels_last), ("nchw", torch.contiguous_format)):
        # Module.to's stubs omit memory_format, which torch accepts.
        encoder = ImageEncoder(64, WorldModelConfig().conv_depth, 256).to(memory_format=memory_format)  # type: ignore[call-overload]
        inputs = images.contiguous(memory_format=memory_format)
        figures[f"encoder_{layout}_ms"] = _median_ms(
            lambda encoder=encoder, inputs=inputs: encoder(inputs).sum().backward(), repeats)[1]

    # World-model update: the defaults vs one choice undone at a time.
    variants: dict[str, dict[str, Any]] = {
        "default": {},
        "conv_depth_16": {"conv_depth": 16},
        "decode_64": {"decode_size": 64},
        "observe_128": {"obs_size": 128},
        "observe_128_patch_stem": {"obs_size": 128, "stem": "patch"},
        "stoch_16x16": {"stoch_classes": 16},
        "deter_200": {"deter_dim": 200, "hidden_dim": 200},
    }
    for name, overrides in variants.items():
        config = dataclasses.replace(WorldModelConfig(), **overrides)
        figures[f"wm_update_cpu_ms_{name}"] = measure_world_model(config, batch, length, repeats)["wm_update_cpu_ms"]

    # Batch shape at the defaults: the same frames as fewer, longer sequences or more, shorter ones.
    for shape_batch, shape_length in ((batch, length), (2 * batch, length // 2), (batch // 2, length)):
        result = measure_world_model(WorldModelConfig(), shape_batch, shape_length, repeats)
        frames_per_update = shape_batch * (shape_length + 1)
        figures[f"wm_frames_per_cpu_s_{shape_batch}x{shape_length}"] = frames_per_update / (
            result["wm_update_cpu_ms"] / 1000.0)

    # CEM at 512 x 10 x 4 with 5 members: float32 vs bfloat16 packed rollouts, eager and compiled, ALAN and LEXA.
    cem_variants = {"fp32": CEMConfig(bfloat16=False), "bf16": CEMConfig(bfloat16=True),
                    "bf16_compiled": CEMConfig(bfloat16=True, compile=True)}
    for objective in ("alan", "lexa"):
        for name, cem in cem_variants.items():
            result = measure_cem(WorldModelConfig(), cem=cem, objective=objective, repeats=repeats)
            figures[f"cem_cpu_ms_{objective}_{name}"] = result["cem_cpu_ms_per_action"]
            figures[f"cem_ms_{objective}_{name}"] = result["cem_ms_per_action"]
            if cem.compile:  # each objective's first compiled plan is its compile (or an inductor-cache load)
                figures[f"cem_compile_s_{objective}"] = result["cem_first_plan_s"]
    return figures


def main(argv: list[str] | None = None) -> int:
    """``python -m benchmarks.models --choices``: the design choices' figures as one JSON object."""
    import argparse
    import json

    from core.runtime import configure_threads

    parser = argparse.ArgumentParser(description="world-model and CEM speed on synthetic batches")
    parser.add_argument("--choices", action="store_true", help="measure_choices(): every size choice against its alternative")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    configure_threads()
    if args.choices:
        figures = measure_choices(repeats=args.repeats)
    else:
        figures = {**measure_world_model(WorldModelConfig(obs_size=128), repeats=args.repeats),
                   **measure_cem(WorldModelConfig(obs_size=128), repeats=args.repeats)}
    print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
