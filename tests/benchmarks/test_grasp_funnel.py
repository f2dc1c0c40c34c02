"""benchmarks/grasp_funnel.py: how far each explored trajectory of a stored run got towards its target's success."""

import csv
import json

import numpy as np
import pytest
import sqlalchemy as sa

from benchmarks.grasp_funnel import COLUMNS, Stages, funnel_rows, longest_pinch, main, stages
from core.kitchen import layout
from core.kitchen.env import PROPRIO_NAMES


def _knife_states(dx: float = 0.0, dz: float = 0.0) -> np.ndarray:
    """kitchen1's object states over three steps (cabinet 1, knife 7, pan 7): the knife moves by (dx, 0, dz) at the
    second step and falls back at the third."""
    start = np.zeros(15)
    start[4] = start[11] = 1.0  # unit quaternions
    start[3] = layout.STOVE_TOP_Z
    later = start.copy()
    later[1] += dx
    later[3] += dz
    return np.stack([start, later, start])


def _gripper(commands, widths):
    """Two steps' actions (gripper commands as given) and proprioception (gripper widths after each step)."""
    actions = np.zeros((len(commands), 7))
    actions[:, 6] = commands
    proprio = np.zeros((len(commands) + 1, 15))
    proprio[0, PROPRIO_NAMES.index("gripper_width")] = 0.08
    proprio[1:, PROPRIO_NAMES.index("gripper_width")] = widths
    return actions, proprio


def test_a_pinch_is_fingers_shut_on_something_for_consecutive_steps():
    # Shut on the handle from the second closed step on (the first is the fingers' step to close).
    assert longest_pinch(*_gripper([1, 1, 1, 1, -1], [0.04, 0.03, 0.03, 0.03, 0.08])) == 3
    # Shut on nothing: the fingers close to about 0.
    assert longest_pinch(*_gripper([1, 1, 1], [0.0, -0.008, 0.001])) == 0
    # Opening breaks a pinch; the longest run counts.
    assert longest_pinch(*_gripper([1, 1, -1, 1, 1, 1, 1], [0.03, 0.03, 0.08, 0.03, 0.03, 0.03, 0.03])) == 3
    # Under a latching rule a small command keeps the fingers shut.
    assert longest_pinch(*_gripper([1, -0.1, -0.1], [0.03, 0.03, 0.03]), deadband=0.5) == 2
    assert longest_pinch(*_gripper([1, -0.1, -0.1], [0.03, 0.03, 0.03]), deadband=0.0) == 0


def test_a_trajectorys_stages_come_from_its_instrumentation_and_its_targets_state():
    info = {"contact_steps": 4, "grasp_hold": 3}
    grip = _gripper([1, 1], [0.03, 0.03])
    lifted = stages("kitchen1", "knife", info, _knife_states(dz=0.05), *grip)
    assert lifted == Stages(touched=True, held=True, pinched=False, moved=True, raised=True, tilted=False,
                            rise=pytest.approx(0.05), hold=3, pinch=1)
    # Found on its side (90 degrees about its long axis): tilted; a hinged target is neither.
    on_side = _knife_states(dz=0.05)
    on_side[:, 4:8] = (np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0)
    assert stages("kitchen1", "knife", info, on_side, *grip).tilted is True
    assert stages("kitchen1", "knife", info, _knife_states(dz=0.05), *grip, pinch=1).pinched is True
    # Pushed along the stove: moved, not raised; the rise is the highest point, not the last.
    pushed = stages("kitchen1", "knife", {"contact_steps": 1, "grasp_hold": 0}, _knife_states(dx=0.05, dz=0.01), *grip)
    assert (pushed.touched, pushed.held, pushed.moved, pushed.raised) == (True, False, True, False)
    assert pushed.rise == pytest.approx(0.01)
    assert stages("kitchen1", "knife", {"contact_steps": 0, "grasp_hold": 0}, _knife_states(), *grip,
                  hold=1).touched is False
    # The thresholds are the caller's.
    assert stages("kitchen1", "knife", info, _knife_states(dz=0.05), *grip, hold=4, raise_by=0.06).held is False
    assert stages("kitchen1", "knife", info, _knife_states(dz=0.05), *grip, raise_by=0.06).raised is False
    # A hinged target has no rise.
    door = stages("kitchen1", "cabinet", info, _knife_states(dz=0.05), *grip)
    assert door.raised is None and door.tilted is None and np.isnan(door.rise) and door.moved is False
    with pytest.raises(ValueError, match="contact instrumentation"):
        stages("kitchen1", "knife", {"contact_steps": 1}, _knife_states(), *grip)


def test_a_stored_runs_rows_count_its_explored_trajectories_by_stage(explored, tmp_path):
    engine, store, run_id, _, data_dir = explored
    trajectories = [store.load(run_id, index) for index in range(store.count(run_id))]
    explored_ones = [t for t in trajectories if t.phase == "explore"]
    expected = [stages("kitchen1", "cabinet", t.info, t.object_state, t.actions, t.proprio) for t in explored_ones]
    (row,) = funnel_rows(engine, finished_only=False)
    assert row["explored"] == len(explored_ones)
    for name in ("touched", "held", "pinched", "moved"):
        assert row[name] == sum(getattr(s, name) for s in expected)
    assert row["held_moved"] == sum(s.held and s.moved for s in expected) <= min(row["held"], row["moved"])
    assert row["raised"] == row["tilted"] == row["tilted_successes"] == "" and np.isnan(row["rise_max"]), \
        "the cabinet's door is not a free body"
    assert row["pinched_moved"] == sum(s.pinched and s.moved for s in expected)
    assert row["hold_max"] == max(t.info["grasp_hold"] for t in explored_ones)
    assert row["pinch_max"] == max(longest_pinch(t.actions, t.proprio) for t in explored_ones)
    assert row["successes"] == sum(bool(t.events["success"]) for t in explored_ones)
    # A looser hold counts at least as many.
    (loose,) = funnel_rows(engine, finished_only=False, hold=1)
    assert loose["held"] >= row["held"]
    blocks = funnel_rows(engine, finished_only=False, block=2)
    assert sum(block["explored"] for block in blocks) == row["explored"]
    assert sum(block["touched"] for block in blocks) == row["touched"]

    out = tmp_path / "funnel.csv"
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(out), "--all"]) == 0
    (written,) = list(csv.DictReader(open(out)))
    assert tuple(written) == COLUMNS and int(written["touched"]) == row["touched"] and written["rise_max"] == ""
    assert main(["--db", str(data_dir / "alan.db"), "--out", str(tmp_path / "finished.csv")]) == 0
    assert list(csv.DictReader(open(tmp_path / "finished.csv"))) == [], "an unfinished run is left out by default"


def test_bad_arguments_and_stores_without_instrumentation_are_refused_with_a_message(explored, tmp_path):
    _, _, _, _, data_dir = explored
    with pytest.raises(SystemExit, match="no database"):
        main(["--db", str(tmp_path / "missing.db")])
    for argv, message in ((["--block", "0"], "--block"), (["--hold", "0"], "--hold"), (["--pinch", "0"], "--pinch"),
                          (["--raise", "0"], "--raise")):
        with pytest.raises(SystemExit, match=message):
            main(["--db", str(data_dir / "alan.db"), *argv])
    # A store written before trajectories carried contact instrumentation names itself.
    import shutil

    old = tmp_path / "old.db"
    shutil.copy(data_dir / "alan.db", old)
    engine = sa.create_engine(f"sqlite:///{old}")
    with engine.begin() as connection:
        for trajectory_id, info in connection.execute(sa.text("select id, info from trajectories")).all():
            info = json.loads(info) if isinstance(info, str) else info
            info.pop("grasp_hold", None)
            connection.execute(sa.text("update trajectories set info = :info where id = :id"),
                               {"info": json.dumps(info), "id": trajectory_id})
    engine.dispose()
    with pytest.raises(SystemExit, match="old.db: trajectories without contact instrumentation"):
        main(["--db", str(old), "--all"])


def test_successes_are_counted_by_the_oracles_event(explored, tmp_path):
    """A hinged door's successes come in pairs (one trajectory opens it, the next closes it): ``events`` says
    which, from the stored events of the successes only."""
    import shutil

    _, _, _, _, data_dir = explored
    copy = tmp_path / "events.db"
    shutil.copy(data_dir / "alan.db", copy)
    engine = sa.create_engine(f"sqlite:///{copy}")
    with engine.begin() as connection:
        ids = connection.execute(sa.text("select id from trajectories where phase = 'explore' order by \"index\"")).scalars().all()
        connection.execute(sa.text("update trajectories set success = 0, event = null"))
        assert len(ids) >= 2
        for trajectory_id, event in zip(ids, ("opened", "closed"), strict=False):
            connection.execute(sa.text("update trajectories set success = 1, event = :event where id = :id"),
                               {"event": event, "id": trajectory_id})
        # A random-phase success is not an explored one's.
        connection.execute(sa.text("update trajectories set success = 1, event = 'opened' where phase = 'random'"))
    (row,) = funnel_rows(engine, finished_only=False)
    engine.dispose()
    assert row["successes"] == 2 and row["events"] == "closed:1 opened:1"
