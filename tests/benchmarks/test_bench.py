"""``alan bench --quick --json`` prints one JSON object with every named figure (tiny sizes; speed is not asserted)."""

from __future__ import annotations

import json
import math
import os

import pytest
import torch

from benchmarks import suite
from benchmarks.api import ApiBench
from benchmarks.exploration import PaperRunBench, TrajectoryBench
from core.explore import resolve
from core.models.config import EnsembleConfig, WorldModelConfig
from core.planning import can_compile
from core.planning.cem import CEMConfig

pytestmark = pytest.mark.slow

TINY = suite.BenchSizes(
    env_steps=1,
    image_size=32,
    change_steps=3,
    change_repeats=1,
    world_model=WorldModelConfig.tiny(),
    wm_batch=2,
    wm_length=3,
    wm_repeats=1,
    cem=CEMConfig(candidates=8, horizon=2, iterations=1, elites=2),
    ensemble=EnsembleConfig(members=2, hidden_dim=16, layers=1),
    cem_repeats=1,
    trajectory=TrajectoryBench(preset="smoke", random_trajectories=1, pretrain_updates=1, explore_trajectories=2),
    paper_run=PaperRunBench(preset="smoke", random_trajectories=1, pretrain_updates=1, explore_trajectories=2),
    store_appends=2,
    list_count=20,
    commit_labels=20,
    export_trajectories=2,
    api=ApiBench(clients=3, requests_per_client=2, trajectories=3, open_seconds=1.0, open_job_preset="smoke",
                repeats=1),
)

FIGURES = {
    "env_hz", "franka_kitchen_v1_hz", "env_hz_ratio", "change_ms_per_frame", "wm_update_ms", "wm_samples_per_s",
    "cem_ms_per_action", "trajectory_s", "store_append_ms", "frame_read_ms", "list_10k_ms", "bytes_per_trajectory",
    "api_label_p50_ms", "api_label_p99_ms", "api_label_requests_per_s",
    "api_label_open_idle_p50_ms", "api_label_open_idle_p99_ms", "api_label_open_p50_ms", "api_label_open_p99_ms",
    "peak_rss_mb", "export_images_ms_per_trajectory",
    "export_video_ms_per_trajectory", "paper_run_s", "paper_run_update_s",
    "paper_run_random_trajectory_s", "paper_run_explore_trajectory_s", "loop_cem_ms_per_action",
    "label_commit_p50_ms", "label_commit_p999_ms", "label_commit_p999_ms_sqlite_checkpoints",
    "reach_change_stored_ms_per_trajectory", "reach_change_recomputed_ms_per_trajectory",
}


def test_bench_quick_json_has_every_named_figure(tmp_path, monkeypatch, capsys):
    from server.cli import main

    monkeypatch.setenv("ALAN_DATA", str(tmp_path / "data"))
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.setattr(suite, "QUICK", TINY)
    torch.set_num_threads(1)

    code = main(["bench", "--quick", "--json", "--work-dir", str(tmp_path)])
    captured = capsys.readouterr()
    figures = json.loads(captured.out)  # exactly one JSON object: anything else on stdout fails here
    assert figures["errors"] == {} and code == 0
    assert "kitchen rates" in captured.err and "API label latency" in captured.err

    missing = FIGURES - set(figures)
    assert not missing, f"missing figures {sorted(missing)}"
    for name in FIGURES:
        assert isinstance(figures[name], float) and math.isfinite(figures[name]) and figures[name] > 0, (
            name, figures[name])
    assert figures["env_hz_ratio"] == pytest.approx(figures["env_hz"] / figures["franka_kitchen_v1_hz"])
    assert figures["api_label_p50_ms"] <= figures["api_label_p99_ms"]
    assert figures["api_requests"] == 3 * 2 and figures["api_clients"] == 3
    assert figures["api_label_server_cpu_ms"] >= 0  # clock ticks: a few requests may cost less than one
    assert figures["wm_samples_per_s"] == pytest.approx(2 * 4 / (figures["wm_update_ms"] / 1000))
    assert figures["cem_evaluations"] == 8
    assert figures["export_trajectories"] == 2 and figures["export_frames"] == 2 * 4
    if (os.cpu_count() or 1) > 1:  # CEM again on every core, eager and compiled (where a C++ compiler is)
        names = ["cem_ms_per_action_all_cores"] + (["cem_compiled_ms_per_action_all_cores", "cem_compile_s"]
                                                   if can_compile() else [])
        for name in names:
            assert math.isfinite(figures[name]) and figures[name] > 0, (name, figures.get(name))
    assert figures["trajectory_preset"] == "smoke/alan"
    # The shortened run's parts, put together as PaperRunBench's docstring says, over the paper schedule.
    paper = resolve("paper").schedule
    parts = (paper.explore_trajectories * figures["paper_run_explore_trajectory_s"],
             paper.explore_trajectories * paper.updates_per_trajectory * figures["paper_run_update_s"])
    # Synchronous (the paper preset's schedule) the sampler and trainer take turns; asynchronous, side by side.
    phase = sum(parts) if paper.synchronous else max(parts)
    assert figures["paper_run_schedule"] == ("synchronous" if paper.synchronous else "asynchronous")
    assert figures["paper_run_s"] == pytest.approx(paper.random_trajectories * figures["paper_run_random_trajectory_s"]
                                                   + paper.pretrain_updates * figures["paper_run_update_s"] + phase)
    assert figures["paper_run_bound"] in ("trainer", "sampler")
    assert figures["trajectory_steps"] == resolve("smoke").env.episode_length
    assert figures["quick"] is True and figures["sizes"]["api"]["clients"] == 3

    machine = figures["machine"]
    assert machine["cores"] >= 1 and machine["torch_threads"] == 1 and machine["device"] == "cpu"
    assert {"torch", "mujoco", "load_average", "load_average_end"} <= set(machine)
    leftovers = [path for path in tmp_path.iterdir() if path.name.startswith("alan-bench-")]
    assert not leftovers, "scratch databases are removed"

    # The saved object renders as docs/benchmarks.md's table without measuring again.
    saved = tmp_path / "bench.json"
    saved.write_text(captured.out)
    assert main(["bench", "--from-json", str(saved), "--markdown"]) == 0
    table = capsys.readouterr().out
    assert table.startswith("Quick run on ") and "failed" not in table
    rows = [line for line in table.splitlines() if line.startswith("| `")]
    assert len(rows) >= 15 and any(f"{figures['env_hz']:.2f} steps/s" in row for row in rows)
