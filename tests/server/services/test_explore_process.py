"""An exploration run in a process of its own: the same content as in a thread, its errors, its stop."""

from __future__ import annotations

import numpy as np
import pytest

from core.types import Cancelled
from server.services.exploration import explore_run
from server.services.explore_process import ExplorationProcessFailed, explore_in_process
from storage import crud
from storage.db import make_engine, session_factory, upgrade
from storage.store import TrajectoryStore

pytestmark = pytest.mark.slow


@pytest.fixture
def lab_dir(tmp_path, install_segmenter):
    def make(name: str):
        data_dir = tmp_path / name
        install_segmenter(data_dir)
        engine = make_engine(f"sqlite:///{data_dir / 'alan.db'}")
        upgrade(engine)
        return data_dir, engine

    yield make


def _new_run(engine, config) -> int:
    with session_factory(engine)() as session:
        return crud.create_run(session, kitchen=config.kitchen, target=config.target, method=config.method,
                               preset="smoke", seed=config.seed, config=config.to_dict()).id


def _stored(engine, run_id: int) -> list[tuple]:
    store = TrajectoryStore(engine)
    return [(item.phase, item.actions, item.change, item.info) for item in
            (store.load(run_id, index) for index in range(store.count(run_id)))]


def test_a_run_in_its_own_process_stores_what_the_same_run_in_a_thread_stores(lab_dir):
    from core.explore import resolve

    config = resolve("smoke", method="alan", seed=3)
    results = {}
    for own_process in (False, True):
        data_dir, engine = lab_dir(f"own_process_{own_process}")
        run_id = _new_run(engine, config)
        events = []
        summary = explore_run(session_factory(engine), TrajectoryStore(engine), data_dir, run_id, config,
                              progress=events.append, own_process=own_process)
        with session_factory(engine)() as session:
            run = crud.get_run(session, run_id)
            assert run.status == "finished" and run.progress == 1.0
            metric_names = crud.metric_names(session, run_id)
        assert {"loss/world_model", "explore/change_sum", "explore/reset_miss"} <= set(metric_names)
        trajectories = [event["done"] for event in events if event["kind"] == "trajectory"]
        assert trajectories == list(range(1, config.schedule.total_trajectories + 1))
        results[own_process] = (summary, _stored(engine, run_id))
    (thread_summary, here), (process_summary, there) = results[False], results[True]
    assert process_summary["stored"] == thread_summary["stored"] == config.schedule.total_trajectories
    assert process_summary["updates"] == thread_summary["updates"]
    for (phase, actions, change, info), (their_phase, their_actions, their_change, their_info) in zip(
            here, there, strict=True):
        assert phase == their_phase
        np.testing.assert_array_equal(actions, their_actions)
        np.testing.assert_array_equal(change, their_change)
        assert info["reset_target"] == their_info["reset_target"]


def test_a_failure_in_the_process_fails_the_run_with_its_traceback(lab_dir):
    from core.explore import resolve

    config = resolve("smoke", method="random", seed=0)
    data_dir, engine = lab_dir("missing")
    store = TrajectoryStore(engine)
    # No such run: the lab's side refuses the first trajectory (the foreign key), the child raises that error.
    with pytest.raises(ExplorationProcessFailed, match="IntegrityError") as failure:
        explore_in_process(str(engine.url), data_dir, 999, config, store, progress=lambda event: None,
                           should_stop=lambda: False, metrics=lambda step, values: None)
    assert "in the exploration process" in str(failure.value) and "Traceback" in str(failure.value)
    assert store.count(999) == 0


def test_a_stop_ends_the_process_at_a_safe_point_with_a_checkpoint(lab_dir):
    from core.explore import resolve
    from core.explore.checkpoint import load_checkpoint, run_dir

    config = resolve("smoke", method="alan", seed=0)
    data_dir, engine = lab_dir("stopped")
    run_id = _new_run(engine, config)
    store = TrajectoryStore(engine)
    events = []
    with pytest.raises(Cancelled):
        explore_in_process(str(engine.url), data_dir, run_id, config, store, progress=events.append,
                           should_stop=lambda: any(event["kind"] == "trajectory" for event in events),
                           metrics=lambda step, values: None)
    stored = store.count(run_id)
    assert 1 <= stored < config.schedule.total_trajectories
    assert load_checkpoint(run_dir(data_dir, run_id))["stored"] == stored
    # And it resumes in a process of its own where it stopped, without duplicates.
    summary = explore_in_process(str(engine.url), data_dir, run_id, config, store, progress=lambda event: None,
                                 should_stop=lambda: False, metrics=lambda step, values: None)
    assert summary["stored"] == store.count(run_id) == config.schedule.total_trajectories


def test_a_child_that_dies_fails_the_run_and_its_lab_goes_on(lab_dir):
    import multiprocessing
    import os
    import signal

    from core.explore import resolve

    config = resolve("smoke", method="random", seed=0)
    data_dir, engine = lab_dir("killed")
    run_id = _new_run(engine, config)
    store = TrajectoryStore(engine)

    def kill_the_child(event):  # as a crash in the simulator would end it, after its first trajectory
        if event["kind"] == "trajectory":
            for child in multiprocessing.active_children():
                if child.name == f"alan-explore-{run_id}":
                    os.kill(child.pid, signal.SIGKILL)

    with pytest.raises(ExplorationProcessFailed, match="died"):
        explore_in_process(str(engine.url), data_dir, run_id, config, store, progress=kill_the_child,
                           should_stop=lambda: False, metrics=lambda step, values: None)
    assert store.count(run_id) >= 1, "what it stored before it died is kept"
    assert not [child for child in multiprocessing.active_children() if child.name.startswith("alan-explore-")]
