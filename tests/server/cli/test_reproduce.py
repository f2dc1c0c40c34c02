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
    from storage.db import make_engine, upgrade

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
        run_reproduction(engine, data_dir, config, out, run_progress=seen.append,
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
    for params in ({"targets": ["sink"]}, {"methods": ["dqn"]}, {"seeds": 0}, {"out": "/etc"}):
        with pytest.raises(ValueError):
            reproduce_config(params)
