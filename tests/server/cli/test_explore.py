"""``alan explore``: SIGKILLed mid-run it resumes from its checkpoint, nothing lost or doubled (its store on SQLite
and on PostgreSQL, named by ``ALAN_DB_URL``); ``--compile`` without a compiler fails before making a run."""

from __future__ import annotations

import gc
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from core.explore.checkpoint import load_checkpoint, run_dir
from core.explore.loop import trajectory_seed
from server.cli import main
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.models import Status
from storage.store import TrajectoryStore

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture
def lab(tmp_path, monkeypatch, install_segmenter, db_url):
    """(store, sessions) over a fresh database (``db_url``, which the commands get as ``ALAN_DB_URL``), and
    ``tmp_path`` the run's data directory, which holds the tests' tiny segmenter."""
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    monkeypatch.setenv("ALAN_DB_URL", db_url)
    install_segmenter(tmp_path)
    engine = make_engine(db_url)
    upgrade(engine)
    yield TrajectoryStore(engine), session_factory(engine)
    engine.dispose()


def test_a_killed_run_resumes_without_losing_or_duplicating_trajectories(lab, tmp_path, capsys, monkeypatch):
    store, sessions = lab
    total, kill_after = 4, 3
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
            time.sleep(0.1)
        process.send_signal(signal.SIGKILL)
        process.wait()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == -signal.SIGKILL
    stored = store.count(run_id)
    assert kill_after <= stored <= total
    checkpoint = load_checkpoint(run_dir(tmp_path, run_id))
    assert checkpoint is not None and checkpoint["stored"] <= stored

    # Resume with the CLI: it reads the saved config and continues at the store's count.
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    assert main(["explore", "--resume", str(run_id), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["resumed_from"] == stored and summary["stored"] == store.count(run_id) == total
    seeds = [store.load(run_id, index).info["reset_seed"] for index in range(total)]
    fresh = {0: trajectory_seed(4, 0), stored: trajectory_seed(4, stored)}
    assert seeds == [fresh.get(index) for index in range(total)]
    assert load_checkpoint(run_dir(tmp_path, run_id))["stored"] == total
    with sessions() as session:
        run = crud.get_run(session, run_id)
        assert run.status == Status.FINISHED and run.progress == 1.0
        assert run.config["method"] == "alan" and run.seed == 4
        assert {"loss/world_model", "explore/change_sum", "time/plan_ms_per_action"} <= set(
            crud.metric_names(session, run_id))
        steps = [checkpoint.step for checkpoint in crud.list_checkpoints(session, run_id)]
        assert steps == sorted(set(steps)) and steps[-1] == total


def test_explore_compile_without_a_compiler_fails_before_making_a_run(cli_settings, capsys, monkeypatch):
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["explore", "--preset", "smoke", "--compile"]) == 2
    assert "C++ compiler" in capsys.readouterr().err
    data = cli_settings.data_dir
    assert not (data / "runs").exists() and not (data / "alan.db").exists()


def test_explore_set_overrides_a_field_and_saves_it_with_the_run(lab, tmp_path, monkeypatch):
    store, sessions = lab
    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    monkeypatch.setenv("MUJOCO_GL", "egl")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["explore", "--preset", "smoke", "--trajectories", "2", "--method", "random",
                     "--set", "planner.weights.normalize=true", "--set", "schedule.awr_every=3"]) == 0
        gc.collect()
    # The command disposes its engine: no pooled connection is left for the garbage collector to find open
    # (psycopg warns of one; CI once failed another test on such a warning).
    assert not [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)]
    from core.explore.checkpoint import load_config

    config = load_config(run_dir(tmp_path, 1))
    assert config.planner.weights.normalize is True and config.schedule.awr_every == 3
    assert config.schedule.batch_size == 2  # the rest of the smoke preset is untouched
    assert store.count(1) == 2


@pytest.mark.parametrize("assignment, message", [
    ("planner.weights.normalise=true", "'planner.weights.normalise' is not a config field"),
    ("planner.weights", "expected KEY=VALUE"),
    ("planner=1", "'planner' is a section"),
    ("schedule.batch_size=0", "the config rejects this value"),
])
def test_explore_set_rejects_a_bad_assignment_before_making_a_run(cli_settings, capsys, assignment, message):
    assert main(["explore", "--preset", "smoke", "--set", assignment]) == 2
    assert message in capsys.readouterr().err
    data = cli_settings.data_dir
    assert not (data / "runs").exists() and not (data / "alan.db").exists()


def test_sigterm_stops_the_run_at_a_safe_point_with_a_checkpoint_of_everything_stored(lab, tmp_path, capsys,
                                                                                      monkeypatch):
    """No periodic checkpoint falls before the signal (every 100 trajectories), so the one the run leaves is
    the one it saved on stopping: it holds every stored trajectory and the training done on them."""
    store, sessions = lab
    total, signal_after = 6, 3
    env = {**os.environ, "ALAN_DATA": str(tmp_path), "ALAN_TORCH_THREADS": "1", "MUJOCO_GL": "egl",
           "PYTHONPATH": str(REPO)}
    command = [sys.executable, "-m", "server.cli", "explore", "--preset", "smoke", "--method", "alan",
               "--target", "cabinet", "--trajectories", str(total), "--seed", "5",
               "--set", "schedule.checkpoint_every=100"]
    process = subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    run_id = 1
    try:
        deadline = time.monotonic() + 300
        while store.count(run_id) < signal_after:
            assert process.poll() is None, process.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "the run did not reach the signal point"
            time.sleep(0.05)
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=300)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    message = stderr.decode()
    assert process.returncode == 130, message[-2000:]
    assert "SIGTERM: stopping run 1 at its next safe point" in message
    assert f"resume with: alan explore --resume {run_id}" in message
    stored = store.count(run_id)
    assert signal_after <= stored < total
    checkpoint = load_checkpoint(run_dir(tmp_path, run_id))
    assert checkpoint is not None and checkpoint["stored"] == stored and checkpoint["updates"] > 0
    with sessions() as session:
        assert crud.get_run(session, run_id).status == Status.STOPPED

    monkeypatch.setenv("ALAN_DATA", str(tmp_path))
    assert main(["explore", "--resume", str(run_id), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["resumed_from"] == stored and summary["stored"] == store.count(run_id) == total
