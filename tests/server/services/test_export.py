"""The LeRobotDataset export of a real smoke run, read back by lerobot 0.4.4's own loader in its own venv."""

from __future__ import annotations

import json
import tarfile

import numpy as np
import pytest

from core.types import Cancelled
from server.errors import Conflict, NotFound, Unprocessable
from server.services.export import archive, export_lerobot
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore
from tests.export.validator import validate, write_expected
from tests.storage.factories import make_trajectory as storage_trajectory


def make_trajectory(rng, steps):
    """A synthetic stored trajectory with the kitchen's 15-D proprioception."""
    record = storage_trajectory(rng, steps=steps)
    record.proprio = rng.normal(size=(steps + 1, 15)).astype(np.float32)
    return record


@pytest.fixture
def engine(tmp_path):
    engine = make_engine(f"sqlite:///{tmp_path / 'alan.db'}")
    upgrade(engine)
    yield engine
    engine.dispose()


@pytest.fixture
def store(engine):
    return TrajectoryStore(engine)


@pytest.fixture
def run(engine):
    with session_factory(engine)() as session:
        return crud.create_run(session, kitchen="kitchen2", target="pot", method="random", preset="smoke", seed=2)


def expected_from_store(store, run, labels_of) -> tuple[dict, list[str], list[dict]]:
    """What the dataset must hold, read from the store directly: T + 1 frames per trajectory, the last
    action zeros."""
    features = {key: [] for key in ("observation.images.policy", "observation.state", "action",
                                    "observation.change", "next.done")}
    tasks, metadata = [], []
    for index in range(store.count(run.id)):
        record = store.load(run.id, index)
        steps = record.length
        features["observation.images.policy"].append(record.frames)
        features["observation.state"].append(record.proprio)
        features["action"].append(np.vstack([record.actions, np.zeros((1, 7), np.float32)]))
        features["observation.change"].append(record.change.astype(np.uint8))
        features["next.done"].append(np.arange(steps + 1) == steps)
        tasks.append(f"explore the {run.target} in {run.kitchen}")
        metadata.append({"alan/run_id": run.id, "alan/trajectory_index": index, "alan/method": run.method,
                         "alan/seed": run.seed, "alan/phase": record.phase,
                         "alan/oracle_success": bool(record.success), "alan/labels": labels_of(index)})
    return features, tasks, metadata


@pytest.fixture(scope="module")
def labelled(explored):
    """The explored smoke run with its first trajectory labelled by two operators, who disagree."""
    engine, store, run_id, _env, _data_dir = explored
    with session_factory(engine)() as session:
        first = crud.get_trajectory_by_index(session, run_id, 0)
        crud.set_label(session, first.id, "ann", True, "the door moved")
        crud.set_label(session, first.id, "ben", False)
        labels = {label.labeller: label for label in crud.current_labels(session, first.id)}
        run = crud.get_run(session, run_id)
    stamps = {name: label.updated_at.isoformat() for name, label in labels.items()}

    def labels_of(index):
        if index != 0:
            return []
        return [{"labeller": "ann", "success": True, "note": "the door moved", "updated_at": stamps["ann"]},
                {"labeller": "ben", "success": False, "note": "", "updated_at": stamps["ben"]}]

    return engine, store, run, labels_of


@pytest.mark.parametrize("video", [False, True], ids=["images", "video"])
def test_lerobot_reads_every_frame_of_the_exported_smoke_run(labelled, tmp_path, video):
    engine, store, run, labels_of = labelled
    events = []
    summary = export_lerobot(engine, store, [run.id], tmp_path / "dataset", video=video, progress=events.append)
    count = store.count(run.id)
    assert summary["episodes"] == count == 4
    assert [event["done"] for event in events] == list(range(1, count + 1))
    features, tasks, metadata = expected_from_store(store, run, labels_of)
    assert summary["frames"] == sum(len(frames) for frames in features["action"])
    checked = validate(tmp_path / "dataset", write_expected(tmp_path / "expected.npz", features, tasks, metadata))
    assert checked["episodes"] == count and checked["frames"] == summary["frames"]
    key = "observation.images.policy"
    assert (checked["video_keys"], checked["image_keys"]) == (([key], []) if video else ([], [key]))
    assert checked["alan"] == ["exported_at", "last_frame", "runs", "version"]
    info = json.loads((tmp_path / "dataset/meta/info.json").read_text())
    assert info["alan"]["runs"][0]["config"] == run.config
    assert info["alan"]["runs"][0]["exported_trajectories"] == count
    if video:
        assert (tmp_path / "dataset/videos" / key / "chunk-000/file-000.mp4").is_file()
        assert checked["lowest_video_psnr"] >= 30.0


def test_a_run_still_exploring_exports_the_trajectories_stored_when_the_export_began(tmp_path, engine, store, run):
    """Trajectories that arrive during the export stay out of it, and the count the export recorded is the
    number it wrote."""
    rng = np.random.default_rng(0)
    with session_factory(engine)() as session:
        crud.update_run(session, run.id, status="running")
    for index in range(3):
        store.append(run.id, index, make_trajectory(rng, steps=4))

    def arrive(event):  # the sampler stores another trajectory while the export is under way
        store.append(run.id, 2 + event["done"], make_trajectory(rng, steps=4))

    summary = export_lerobot(engine, store, [run.id], tmp_path / "dataset", progress=arrive)
    assert store.count(run.id) == 6
    assert summary["episodes"] == 3
    info = json.loads((tmp_path / "dataset/meta/info.json").read_text())
    assert info["total_episodes"] == 3
    assert (info["alan"]["runs"][0]["status"], info["alan"]["runs"][0]["exported_trajectories"]) == ("running", 3)


def test_bad_runs_get_clear_errors(tmp_path, engine, store, run):
    with pytest.raises(NotFound, match="no run with id 999"):
        export_lerobot(engine, store, [999], tmp_path / "a")
    with pytest.raises(Unprocessable, match="no stored trajectories"):
        export_lerobot(engine, store, [run.id], tmp_path / "b")
    with pytest.raises(Unprocessable, match="repeat"):
        export_lerobot(engine, store, [run.id, run.id], tmp_path / "c")
    with pytest.raises(Unprocessable, match="at least one run"):
        export_lerobot(engine, store, [], tmp_path / "d")
    store.append(run.id, 0, make_trajectory(np.random.default_rng(0), steps=3))
    with session_factory(engine)() as session:
        bigger = crud.create_run(session, kitchen="kitchen1", target="knife", method="ec", preset="small")
        reach = crud.create_run(session, kitchen="kitchen1", target="knife", method="ec", preset="small",
                                config={"reach": {"source_run": run.id}})
    record = make_trajectory(np.random.default_rng(1), steps=3)
    record.frames = np.zeros((4, 32, 32, 3), np.uint8)
    store.append(bigger.id, 0, record)
    with pytest.raises(Unprocessable, match="one image size"):
        export_lerobot(engine, store, [run.id, bigger.id], tmp_path / "e")
    with pytest.raises(Unprocessable, match="goal-reaching trials"):
        export_lerobot(engine, store, [reach.id], tmp_path / "f")
    assert not any((tmp_path / name).exists() for name in "abcdef")


def test_the_export_writes_only_inside_its_directory_and_refuses_a_full_one(tmp_path, engine, store, run):
    store.append(run.id, 0, make_trajectory(np.random.default_rng(1), steps=3))
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    with pytest.raises(Conflict, match="not empty"):
        export_lerobot(engine, store, [run.id], tmp_path / "full")
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["keep.txt"]
    before = {p for p in tmp_path.iterdir()}
    export_lerobot(engine, store, [run.id], tmp_path / "out" / ".." / "dataset")
    assert {p for p in tmp_path.iterdir()} - before == {tmp_path / "dataset"}
    written = [p for p in (tmp_path / "dataset").rglob("*") if p.is_file()]
    assert all(p.resolve().is_relative_to((tmp_path / "dataset").resolve()) for p in written)

    size = archive(tmp_path / "dataset", tmp_path / "dataset.tar", "mine")
    with tarfile.open(tmp_path / "dataset.tar") as tar:
        members = tar.getmembers()
    assert size == (tmp_path / "dataset.tar").stat().st_size
    assert sorted(m.name for m in members) == sorted(f"mine/{p.relative_to(tmp_path / 'dataset').as_posix()}" for p in written)
    assert all(m.isfile() and not m.name.startswith("/") and ".." not in m.name.split("/") for m in members)
    with pytest.raises(Unprocessable, match="must match"):
        archive(tmp_path / "dataset", tmp_path / "x.tar", "../escape")


def test_a_cancelled_export_leaves_nothing_behind(tmp_path, engine, store, run):
    for index in range(3):
        store.append(run.id, index, make_trajectory(np.random.default_rng(index), steps=3))
    with pytest.raises(Cancelled):
        export_lerobot(engine, store, [run.id], tmp_path / "dataset", should_stop=lambda: True)
    assert not (tmp_path / "dataset").exists()
