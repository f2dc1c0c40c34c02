"""``alan export lerobot``: several runs into one dataset that lerobot reads, a progress bar, clear refusals."""

from __future__ import annotations

import json

import numpy as np

from server.cli import main
from server.lab import open_database
from storage import crud
from storage.db import session_factory
from storage.store import TrajectoryStore
from tests.export.validator import validate, write_expected
from tests.storage.factories import make_trajectory


def _stored_runs(settings) -> tuple[list, dict]:
    """Two runs of different settings, 2 and 1 trajectories, with 15-D proprioception as the kitchen's."""
    engine = open_database(settings)
    store = TrajectoryStore(engine)
    rng = np.random.default_rng(4)
    features = {key: [] for key in ("observation.images.policy", "observation.state", "action",
                                    "observation.change", "next.done")}
    runs, tasks, metadata = [], [], []
    for kitchen, target, count in (("kitchen1", "knife", 2), ("kitchen2", "fridge", 1)):
        with session_factory(engine)() as session:
            run = crud.create_run(session, kitchen=kitchen, target=target, method="ec", preset="smoke", seed=7)
        runs.append(run)
        for index in range(count):
            record = make_trajectory(rng, steps=3 + index, success=index == 1)
            record.proprio = rng.normal(size=(record.length + 1, 15)).astype(np.float32)
            store.append(run.id, index, record)
            features["observation.images.policy"].append(record.frames)
            features["observation.state"].append(record.proprio)
            features["action"].append(np.vstack([record.actions, np.zeros((1, 7), np.float32)]))
            features["observation.change"].append(record.change.astype(np.uint8))
            features["next.done"].append(np.arange(record.length + 1) == record.length)
            tasks.append(f"explore the {target} in {kitchen}")
            metadata.append({"alan/run_id": run.id, "alan/kitchen": kitchen, "alan/trajectory_index": index,
                             "alan/oracle_success": index == 1, "alan/labels": []})
    engine.dispose()
    return runs, {"features": features, "tasks": tasks, "metadata": metadata}


def test_two_runs_export_into_one_dataset_that_lerobot_reads(cli_settings, tmp_path, capsys):
    runs, expected = _stored_runs(cli_settings)
    out = tmp_path / "two-runs"
    assert main(["export", "lerobot", "--run", str(runs[0].id), "--run", str(runs[1].id), "--out", str(out),
                 "--images", "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert (summary["episodes"], summary["tasks"], summary["runs"]) == (3, 2, [runs[0].id, runs[1].id])
    assert "exporting trajectories" in captured.err and "3/3" in captured.err
    checked = validate(out, write_expected(tmp_path / "expected.npz", expected["features"], expected["tasks"],
                                           expected["metadata"]))
    assert (checked["episodes"], checked["frames"]) == (3, 4 + 5 + 4)


def test_a_bad_run_or_a_full_directory_is_refused_with_a_message(cli_settings, tmp_path, capsys):
    runs, _ = _stored_runs(cli_settings)
    assert main(["export", "lerobot", "--run", "424242", "--out", str(tmp_path / "a")]) == 2
    assert "alan export lerobot: no run with id 424242" in capsys.readouterr().err
    assert not (tmp_path / "a").exists()
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("keep")
    assert main(["export", "lerobot", "--run", str(runs[0].id), "--out", str(tmp_path / "full")]) == 2
    assert "is not empty" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["notes.txt"]
