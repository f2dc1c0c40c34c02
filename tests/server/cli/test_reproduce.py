"""``alan reproduce`` end to end at smoke scale: one object x two methods x one seed, stopped, resumed, skipped."""

from __future__ import annotations

import csv
import json

import pytest

from core.reproduce import ReproduceConfig
from core.types import Cancelled

pytestmark = pytest.mark.slow


@pytest.fixture
def lab_data(tmp_path, monkeypatch, install_segmenter):
    """A fresh data directory ``tmp_path/data`` holding the tests' tiny robot segmenter, so nothing trains
    m_phi; it is in the environment too, for the ``alan reproduce`` run in-process."""
    monkeypatch.setenv("ALAN_DATA", str(tmp_path / "data"))
    monkeypatch.setenv("ALAN_TORCH_THREADS", "1")
    install_segmenter(tmp_path / "data")
    return tmp_path


def _runs(engine) -> list:
    from storage import crud
    from storage.db import session_factory

    with session_factory(engine)() as session:
        return [(run.id, run.name, run.status.value) for run in crud.list_runs(session)]


def test_reproduce_writes_the_report_resumes_a_stopped_run_and_skips_finished_ones(lab_data, capsys):
    from core.explore import resolve
    from server.cli import main
    from server.services.reproduce import run_reproduction
    from storage import crud
    from storage.db import make_engine, session_factory, upgrade

    out = lab_data / "out"
    config = ReproduceConfig(preset="smoke", targets=("cabinet",), methods=("alan", "random"), seeds=1,
                             features="pixels")
    data_dir = lab_data / "data"
    engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
    upgrade(engine)
    trajectories = resolve("smoke").schedule.total_trajectories

    # Stop during the second run's exploration: the first run is finished, the second is left stopped.
    seen = []
    with pytest.raises(Cancelled):
        run_reproduction(engine, data_dir, config, out, run_progress=seen.append, operator="bea",
                         should_stop=lambda: any(e.get("run") == "cabinet/random/seed0" and e.get("kind") == "trajectory"
                                                 for e in seen))
    first_runs = _runs(engine)
    assert [(name, status) for _, name, status in first_runs] == [
        ("reproduce cabinet/random/seed0", "stopped"), ("reproduce cabinet/alan/seed0", "finished")]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["runs"]["cabinet/alan/seed0"]["explored"] and not manifest["runs"]["cabinet/random/seed0"]["explored"]

    # The command continues: the first run is skipped, the stopped one resumes under the same id, both reach.
    assert main(["reproduce", "--preset", "smoke", "--out", str(out), "--targets", "cabinet", "--methods", "alan",
                 "random", "--seeds", "1", "--features", "pixels", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    manifest = json.loads((out / "manifest.json").read_text())
    assert summary["runs"] == {name: entry["run_id"] for name, entry in manifest["runs"].items()}
    assert all(entry["explored"] and entry["reached"] for entry in manifest["runs"].values())
    runs = _runs(engine)
    reproduce_runs = [run for run in runs if run[1].startswith("reproduce ")]
    assert [run[0] for run in reproduce_runs] == [run[0] for run in first_runs], "no new exploration run"
    with session_factory(engine)() as session:
        # The job that created the runs was bea's; the command line that finished them (and reached) is no one's.
        operators = {run.name: run.operator for run in crud.list_runs(session)}
        assert {name: who for name, who in operators.items() if name.startswith("reproduce ")} == {
            "reproduce cabinet/alan/seed0": "bea", "reproduce cabinet/random/seed0": "bea"}
        assert {who for name, who in operators.items() if not name.startswith("reproduce ")} == {None}
    assert all(status == "finished" for _, _, status in runs)
    assert summary["trajectories"] == 2 * trajectories and summary["trials"] == 2 * 10

    for name in ("figure", "trajectories", "curves", "table_md", "table_csv", "trials"):
        assert (out / summary["files"][name].split("/")[-1]).stat().st_size > 0, name
    assert (out / "exploration.png").read_bytes()[:4] == b"\x89PNG"
    with open(out / "exploration_trajectories.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 2 * trajectories and {row["method"] for row in rows} == {"alan", "random"}
    table = (out / "goal_table.md").read_text().splitlines()
    assert table[0] == "| | Cabinet |" and [line.split(" |")[0] for line in table[2:]] == ["| ALAN", "| RANDOM"]
    with open(out / "goal_table.csv") as handle:
        assert [(row["method"], row["trials"]) for row in csv.DictReader(handle)] == [("alan", "10"), ("random", "10")]

    # A third invocation finds everything finished: nothing explored, nothing reached again.
    events = []
    again = run_reproduction(engine, data_dir, config, out, progress=events.append)
    stages = [event for event in events if event["stage"] in ("explore", "reach")]
    assert len(stages) == 4 and all(event["skipped"] for event in stages)
    assert _runs(engine) == runs and again["trials"] == 20
    engine.dispose()


def test_an_explore_only_reproduction_writes_one_results_row_per_run_from_the_store(lab_data, capsys):
    from server.cli import main

    results = lab_data / "results" / "exploration.csv"
    assert main(["reproduce", "--preset", "smoke", "--out", str(lab_data / "out"), "--targets", "pot", "--methods",
                 "random", "--seeds", "2", "--no-reach", "--results", str(results), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["trials"] == 0 and len(summary["runs"]) == 2
    with open(results) as handle:
        rows = list(csv.DictReader(handle))
    assert [(row["kitchen"], row["target"], row["method"], row["seed"], row["preset"]) for row in rows] == [
        ("kitchen2", "pot", "random", "0", "smoke"), ("kitchen2", "pot", "random", "1", "smoke")]
    explored = [int(row["explored"]) for row in rows]
    assert explored == [2, 2], explored  # the smoke preset's explored phase
    successes = {int(row["seed"]): int(row["successes"]) for row in rows}
    trajectories = list(csv.DictReader(open(lab_data / "out" / "exploration_trajectories.csv")))
    for seed, count in successes.items():
        stored = [row for row in trajectories if row["seed"] == str(seed) and row["phase"] == "explore"]
        assert count == sum(int(row["success"]) for row in stored)
    assert all(float(row["wall_s"]) > 0 for row in rows)


def test_reproduce_job_parameters_are_validated():
    from server.services.reproduce import reproduce_config

    config = reproduce_config({"preset": "smoke", "targets": ["knife"], "methods": ["alan"], "seeds": 1})
    assert config.keys()[0].name == "knife/alan/seed0"
    # A slice of a grid: seeds 1 and 2 only, keyed by their own seeds (so its rows merge beside seed 0's).
    sliced = reproduce_config({"preset": "smoke", "targets": ["knife"], "methods": ["alan", "lexa"], "seeds": 2,
                               "first_seed": 1})
    assert [key.name for key in sliced.keys()] == ["knife/alan/seed1", "knife/lexa/seed1", "knife/alan/seed2",
                                                   "knife/lexa/seed2"]
    for params in ({"targets": ["sink"]}, {"methods": ["dqn"]}, {"seeds": 0}, {"out": "/etc"}, {"first_seed": -1}):
        with pytest.raises(ValueError):
            reproduce_config(params)


def test_a_two_by_two_by_two_grid_killed_mid_cell_resumes_and_its_csvs_match_the_store(lab_data):
    """2 objects x 2 methods x 2 seeds at the smoke preset: the process is SIGKILLed while the third run
    explores, the same command finishes the grid, and exploration.csv, goals.csv, the figure and the
    table agree with what the store holds."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import sqlalchemy as sa

    from core.reproduce.summary import read_results
    from storage import crud
    from storage.crud import TrajectoryFilter
    from storage.db import make_engine, session_factory

    out, results, goals = lab_data / "out", lab_data / "results" / "exploration.csv", lab_data / "results" / "goals.csv"
    command = [sys.executable, "-m", "server.cli", "reproduce", "--preset", "smoke", "--out", str(out), "--targets",
               "cabinet", "shelf", "--methods", "alan", "random", "--seeds", "2", "--features", "pixels",
               "--results", str(results), "--goal-results", str(goals), "--json"]
    environment = {**os.environ, "ALAN_DATA": str(lab_data / "data"), "ALAN_TORCH_THREADS": "1"}
    database = lab_data / "data" / "alan.db"

    def third_run_has_trajectories() -> bool:
        if not database.exists():
            return False
        engine = make_engine(f"sqlite:///{database}")
        try:
            with engine.connect() as connection:
                runs = connection.execute(sa.text("SELECT id FROM runs ORDER BY id")).scalars().all()
                if len(runs) < 3:
                    return False
                count = connection.execute(sa.text("SELECT count(*) FROM trajectories WHERE run_id = :r"),
                                           {"r": runs[2]}).scalar_one()
                return count >= 1
        except sa.exc.OperationalError:  # the schema is still being created
            return False
        finally:
            engine.dispose()

    process = subprocess.Popen(command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 1200  # generous: a loaded 2-core machine, not a timing test
    while not third_run_has_trajectories():
        assert process.poll() is None, "the grid finished before it could be killed"
        assert time.monotonic() < deadline, "the third run never started"
        time.sleep(0.05)
    process.send_signal(signal.SIGKILL)
    process.wait()
    manifest = json.loads((out / "manifest.json").read_text())
    finished = [name for name, entry in manifest["runs"].items() if entry["explored"]]
    assert finished == ["cabinet/alan/seed0", "cabinet/random/seed0"], manifest["runs"]
    assert [row.seed for row in read_results(results)] == [0, 0], "a killed cell writes no row"

    resumed = subprocess.run(command, env=environment, capture_output=True, text=True, timeout=1800)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    summary = json.loads(resumed.stdout)
    assert len(summary["runs"]) == 8 and summary["trials"] == 8 * 10

    engine = make_engine(f"sqlite:///{database}")
    with session_factory(engine)() as session:
        runs = {run.id: run for run in crud.list_runs(session)}
        explored = [run for run in runs.values() if run.name.startswith("reproduce ")]
        assert len(explored) == 8, "the killed run was resumed, not started again"
        expected_rows = set()
        for run in explored:
            count = crud.count_trajectories(session, TrajectoryFilter(run_id=run.id, phase="explore"))
            wins = crud.count_trajectories(session, TrajectoryFilter(run_id=run.id, phase="explore", success=True))
            assert count == 2, (run.name, count)  # the smoke preset's explored phase, none lost or doubled
            expected_rows.add((run.kitchen, run.target, run.method, run.seed, run.preset, count, wins))
        stored_trials = {}
        for goal_id in summary["goals"].values():
            for trial in crud.list_goal_trials(session, goal_id=goal_id):
                stored_trials.setdefault(trial.run_id, []).append(trial)
    engine.dispose()
    rows = read_results(results)
    assert {(r.kitchen, r.target, r.method, r.seed, r.preset, r.explored, r.successes) for r in rows} == expected_rows
    with open(goals) as handle:
        goal_rows = list(csv.DictReader(handle))
    assert len(goal_rows) == 8
    for row in goal_rows:
        run = next(run for run in explored if (run.target, run.method, str(run.seed)) ==
                   (row["target"], row["method"], row["seed"]))
        trials = stored_trials[run.id]
        assert int(row["trials"]) == len(trials) == 10
        assert int(row["successes"]) == sum(bool(trial.oracle_success) for trial in trials)
    assert (out / "exploration.png").read_bytes()[:4] == b"\x89PNG"
    table = (out / "goal_table.md").read_text().splitlines()
    assert table[0] == "| | Cabinet | Top Shelf |", table[0]
    with open(out / "exploration_curves.csv") as handle:
        curves = list(csv.DictReader(handle))
    assert {(row["target"], row["method"], row["seeds"]) for row in curves} == {
        (target, method, "2") for target in ("cabinet", "shelf") for method in ("alan", "random")}


def test_ray_options_are_checked_before_anything_starts(tmp_path):
    from server.cli import main

    out = str(tmp_path / "out")
    with pytest.raises(SystemExit, match="--ray-cpus sizes a local cluster"):
        main(["reproduce", "--preset", "smoke", "--out", out, "--ray", "127.0.0.1:6379", "--ray-cpus", "2"])
    with pytest.raises(SystemExit, match="max_in_flight"):
        main(["reproduce", "--preset", "smoke", "--out", out, "--ray", "--max-in-flight", "0"])
    assert not (tmp_path / "out").exists()
