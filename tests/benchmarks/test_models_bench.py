"""benchmarks/models.py returns every figure it promises (tiny sizes; speed is never asserted)."""

from __future__ import annotations

import torch

from benchmarks.models import measure_cem, measure_world_model
from core.models import EnsembleConfig, WorldModelConfig
from core.planning import CEMConfig


def test_world_model_and_cem_figures():
    torch.set_num_threads(1)
    config = WorldModelConfig.tiny()
    update = measure_world_model(config, batch=2, length=3, repeats=1, image_size=32)
    assert set(update) == {"wm_update_ms", "wm_update_cpu_ms", "wm_samples_per_s", "wm_parameters"}
    assert update["wm_update_ms"] > 0 and update["wm_parameters"] > 0
    cem = CEMConfig(candidates=8, horizon=3, iterations=2, elites=2)
    # The small and paper presets' change head reads s_0 (change_from_start): the bench plans with it too.
    reads_start = WorldModelConfig.tiny(change_from_start=True)
    for planned, objective in ((config, "alan"), (config, "lexa"), (reads_start, "alan")):
        planning = measure_cem(planned, cem=cem, ensemble=EnsembleConfig(members=2, hidden_dim=8),
                               objective=objective, repeats=1)
        assert planning["cem_ms_per_action"] > 0 and planning["cem_evaluations"] == 16.0, planning
