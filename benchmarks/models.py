"""World-model update and CEM planning speed on synthetic batches of the lab's shapes."""

from __future__ import annotations

import statistics
import time

import torch

from core.models import ChangeEnsemble, EnsembleConfig, LatentEnsemble, WorldModel, WorldModelConfig
from core.planning import CEMConfig, alan, latent_disagreement, plan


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
    if objective == "alan":
        score_fn = alan(model, ChangeEnsemble(ensemble, config, device).eval(), start)
    else:
        score_fn = latent_disagreement(model, LatentEnsemble(ensemble, config, device).eval(), start)
    mean = torch.zeros(cem.horizon, config.action_dim, device=device)
    generator = torch.Generator(device=device).manual_seed(0)
    with torch.inference_mode():
        ms, cpu_ms = _median_ms(lambda: plan(score_fn, cem, mean, generator=generator), repeats)
    return {"cem_ms_per_action": ms, "cem_cpu_ms_per_action": cpu_ms, "cem_evaluations": float(cem.evaluations)}
