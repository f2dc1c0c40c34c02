"""Kill-and-resume: ``alan explore`` SIGKILLed mid-run resumes from its checkpoint, nothing lost or doubled."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from core.explore import run_exploration
from core.explore.checkpoint import load_checkpoint, load_config, run_dir
from core.explore.loop import trajectory_seed

REPO = Path(__file__).resolve().parents[3]


def test_a_killed_run_resumes_without_losing_or_duplicating_trajectories(lab, kitchen, tmp_path):
    store, _, _ = lab
    total, kill_after = 5, 3
    env = {**os.environ, "ALAN_DATA": str(tmp_path), "ALAN_TORCH_THREADS": "1", "MUJOCO_GL": "egl",
           "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-m", "server.cli", "explore", "--preset", "smoke", "--method", "alan",
               "--target", "cabinet", "--trajectories", str(total), "--seed", "4"]
    process = subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    run_id = 1
    try:
        # Wait for the run to get past a few trajectories (the deadline only guards a hung child).
        deadline = time.monotonic() + 300
        while store.count(run_id) < kill_after:
            assert process.poll() is None, process.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "the run did not reach the kill point"
            time.sleep(0.2)
        process.send_signal(signal.SIGKILL)
        process.wait()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    stored = store.count(run_id)
    assert kill_after <= stored < total
    directory = run_dir(run_id)
    checkpoint = load_checkpoint(directory)
    assert checkpoint is not None and checkpoint["stored"] <= stored

    config = load_config(directory)
    summary = run_exploration(config, store, run_id, env=kitchen)
    assert summary["resumed_from"] == stored
    assert store.count(run_id) == total
    seeds = [store.load(run_id, index).info["reset_seed"] for index in range(total)]
    fresh = {0: trajectory_seed(config.seed, 0), stored: trajectory_seed(config.seed, stored)}
    assert seeds == [fresh.get(index) for index in range(total)]
    assert load_checkpoint(directory)["stored"] == total
