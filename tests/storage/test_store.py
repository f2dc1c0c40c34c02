"""The trajectory store: round trip, duplicates, sampling shapes and windows, top-by-change, frames, cache."""

from __future__ import annotations

import numpy as np
import pytest
import sqlalchemy as sa

from storage import codecs, crud
from storage.store import DuplicateTrajectoryError, TrajectoryStore
from tests.storage.factories import make_trajectory


def test_round_trip_is_exact(store, run, rng):
    original = make_trajectory(rng, steps=6, size=20, success=True)
    trajectory_id = store.append(run.id, 0, original)
    fresh = TrajectoryStore(store.engine)  # an empty cache: everything comes from the database
    loaded = fresh.load(run.id, 0)
    for name in ("frames", "actions", "proprio", "change", "change_sum", "object_state", "predicted_reward"):
        expected, actual = getattr(original, name), getattr(loaded, name)
        assert actual.shape == expected.shape, name
        assert actual.dtype == expected.dtype, name
        np.testing.assert_array_equal(actual, expected, err_msg=name)
    assert loaded.events == {"success": True, "event": "opened", "step": 6}
    assert loaded.info == {"interventions": 1, "reset_target": [0.1, 0.2, 0.3]}
    assert loaded.phase == "explore" and loaded.success and loaded.length == 6
    np.testing.assert_array_equal(fresh.frames(trajectory_id), original.frames)
    np.testing.assert_array_equal(fresh.change(trajectory_id), original.change)


def test_metadata_row(store, run, rng, session):
    original = make_trajectory(rng, steps=4, size=12, success=True, phase="random")
    trajectory_id = store.append(run.id, 7, original)
    row = crud.get_trajectory(session, trajectory_id)
    assert (row.run_id, row.index, row.phase, row.length, row.height, row.width) == (
        run.id,
        7,
        "random",
        4,
        12,
        12,
    )
    assert row.change_total == pytest.approx(float(original.change_sum.sum()))
    assert row.success is True and row.event == "opened"
    assert crud.get_trajectory_by_index(session, run.id, 7).id == trajectory_id


def test_missing_reward_stays_missing(store, run, rng):
    store.append(run.id, 0, make_trajectory(rng, with_reward=False))
    assert TrajectoryStore(store.engine).load(run.id, 0).predicted_reward is None


def test_duplicate_index_is_refused_and_nothing_is_written(store, run, rng, session):
    store.append(run.id, 0, make_trajectory(rng))
    with pytest.raises(DuplicateTrajectoryError):
        store.append(run.id, 0, make_trajectory(rng))
    assert store.count(run.id) == 1
    assert crud.count_trajectories(session) == 1


def test_unknown_run_is_refused(store, rng):
    with pytest.raises(sa.exc.IntegrityError):
        store.append(999, 0, make_trajectory(rng))
    assert store.count(999) == 0


def test_count_is_per_run(store, run, session, rng):
    other = crud.create_run(session, kitchen="kitchen2", target="pot", method="random", preset="smoke")
    for index in range(3):
        store.append(run.id, index, make_trajectory(rng))
    store.append(other.id, 0, make_trajectory(rng))
    assert (store.count(run.id), store.count(other.id)) == (3, 1)


def test_sample_shapes_and_windows(store, run, rng):
    originals = [make_trajectory(rng, steps=6, size=16, change_size=8) for _ in range(3)]
    for index, trajectory in enumerate(originals):
        store.append(run.id, index, trajectory)
    batch = store.sample(run.id, batch=5, length=4, rng=np.random.default_rng(1))
    assert batch["frames"].shape == (5, 5, 16, 16, 3) and batch["frames"].dtype == np.uint8
    assert batch["actions"].shape == (4, 5, 7) and batch["actions"].dtype == np.float32
    assert batch["change"].shape == (5, 5, 8, 8) and batch["change"].dtype == np.float32
    assert batch["proprio"].shape == (5, 5, 9)
    # Every sampled column is a contiguous window of one stored trajectory, aligned across keys.
    for column in range(5):
        matches = [
            (trajectory, start)
            for trajectory in originals
            for start in range(3)
            if np.array_equal(trajectory.frames[start : start + 5], batch["frames"][:, column])
        ]
        assert len(matches) == 1, column
        trajectory, start = matches[0]
        np.testing.assert_array_equal(batch["actions"][:, column], trajectory.actions[start : start + 4])
        np.testing.assert_array_equal(batch["change"][:, column], trajectory.change[start : start + 5])
        np.testing.assert_array_equal(batch["proprio"][:, column], trajectory.proprio[start : start + 5])


def test_sample_is_reproducible_and_skips_short_trajectories(store, run, rng):
    store.append(run.id, 0, make_trajectory(rng, steps=2))
    store.append(run.id, 1, make_trajectory(rng, steps=6))
    first = store.sample(run.id, 4, 5, np.random.default_rng(3))
    second = store.sample(run.id, 4, 5, np.random.default_rng(3))
    np.testing.assert_array_equal(first["frames"], second["frames"])
    long_one = store.load(run.id, 1)
    for column in range(4):
        assert any(np.array_equal(long_one.frames[s : s + 6], first["frames"][:, column]) for s in range(2))
    with pytest.raises(ValueError, match="at least 7"):
        store.sample(run.id, 1, 7, rng)


def test_sample_draws_in_an_order_every_database_gives(store, run, rng):
    """The candidates are taken in (total change, id) order, what SQLite's index on (run, change) returns, on any
    database: PostgreSQL's own order follows its plan (a heap scan, or that index), so the same generator could
    draw other trajectories from the same data, and a run written there would train on other batches."""
    for index in range(8):
        store.append(run.id, index, make_trajectory(rng, steps=5))
    loaded = [store.load(run.id, index) for index in range(8)]
    totals = [float(item.change_sum.sum()) for item in loaded]
    assert sorted(totals) != totals, "the test needs change totals out of insertion order"
    order = sorted(range(8), key=lambda index: (totals[index], index))
    with store.engine.begin() as connection:  # statistics, as a database's background analysis gathers them
        connection.execute(sa.text("ANALYZE"))
    batch = store.sample(run.id, 16, 5, np.random.default_rng(11))
    picks = np.random.default_rng(11).integers(8, size=16)
    for column, pick in enumerate(picks):
        np.testing.assert_array_equal(batch["actions"][:, column], loaded[order[pick]].actions)


def test_sample_from_the_newest_draws_only_the_runs_highest_indices(store, run, session, rng):
    """``newest`` keeps the run's trajectories of the highest indices (whatever order they were appended in and
    whatever another run holds), then the usual length filter and uniform draw among them."""
    other = crud.create_run(session, kitchen="kitchen2", target="pot", method="random", preset="smoke")
    for index in (3, 0, 5, 1, 4, 2):  # appended out of order: indices, not ids, say which are newest
        store.append(run.id, index, make_trajectory(rng, steps=2 if index == 5 else 5))
    store.append(other.id, 9, make_trajectory(rng, steps=5))
    loaded = {index: store.load(run.id, index) for index in range(6)}
    batch = store.sample(run.id, 64, 5, np.random.default_rng(5), newest=3)
    drawn = {
        next(index for index, item in loaded.items() if np.array_equal(item.actions, batch["actions"][:, column]))
        for column in range(64)
    }
    assert drawn == {3, 4}, drawn  # the newest three are 5, 4 and 3; 5 is too short for a window of 5
    assert {
        next(index for index, item in loaded.items() if np.array_equal(item.actions, column))
        for column in store.sample(run.id, 64, 5, np.random.default_rng(5))["actions"].transpose(1, 0, 2)
    } == {0, 1, 2, 3, 4}
    with pytest.raises(ValueError, match="among its 1 newest"):
        store.sample(run.id, 1, 5, rng, newest=1)
    with pytest.raises(AssertionError):
        store.sample(run.id, 1, 5, rng, newest=0)


def test_sample_uses_the_cache(store, run, rng):
    for index in range(2):
        store.append(run.id, index, make_trajectory(rng))
    store.sample(run.id, 8, 3, rng)
    misses = store.cache.misses
    assert misses <= 2
    for _ in range(5):
        store.sample(run.id, 8, 3, rng)
    assert store.cache.misses == misses


def test_cache_is_bounded(engine, run, rng):
    store = TrajectoryStore(engine, cache_bytes=3 * 6 * 16 * 16 * 3)
    for index in range(6):
        store.append(run.id, index, make_trajectory(rng))
    for index in range(6):
        store.load(run.id, index)
    assert len(store.cache) <= 2
    assert store.cache.bytes <= store.cache.max_bytes


def test_returned_arrays_are_read_only(store, run, rng):
    store.append(run.id, 0, make_trajectory(rng))
    with pytest.raises(ValueError):
        store.load(run.id, 0).frames[0, 0, 0, 0] = 1


def test_top_by_change(store, run, rng):
    totals = []
    for index in range(5):
        trajectory = make_trajectory(rng)
        totals.append(float(trajectory.change_sum.sum()))
        store.append(run.id, index, trajectory)
    top = store.top_by_change(run.id, 3)
    assert [float(t.change_sum.sum()) for t in top] == sorted(totals, reverse=True)[:3]
    assert len(store.top_by_change(run.id, 10)) == 5


def test_frame_png_is_the_frame(store, run, rng):
    original = make_trajectory(rng, steps=3, size=24)
    trajectory_id = store.append(run.id, 0, original)
    for t in range(4):
        png = store.frame_png(trajectory_id, t)
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        np.testing.assert_array_equal(codecs.decode_png(png), original.frames[t])
    with pytest.raises(KeyError):
        store.frame_png(trajectory_id, 4)


def test_load_missing(store, run):
    with pytest.raises(KeyError):
        store.load(run.id, 0)
    with pytest.raises(KeyError):
        store.get(12345)


def test_deleted_ids_are_not_reused_so_the_cache_stays_true(store, run, session, rng):
    first = make_trajectory(rng)
    old_id = store.append(run.id, 0, first)
    store.load(run.id, 0)  # now cached under old_id
    assert crud.delete_run(session, run.id)
    newer = crud.create_run(session, kitchen="kitchen1", target="knife", method="alan", preset="smoke")
    assert newer.id != run.id
    second = make_trajectory(rng)
    new_id = store.append(newer.id, 0, second)
    assert new_id != old_id
    np.testing.assert_array_equal(store.load(newer.id, 0).frames, second.frames)


def test_appended_trajectory_is_cached_as_load_returns_it(store, run, rng):
    original = make_trajectory(rng, success=True)
    trajectory_id = store.append(run.id, 0, original)
    original.frames[0, 0, 0, 0] ^= 1  # the caller's arrays stay theirs: changing them changes nothing stored
    cached = store.load(run.id, 0)
    assert store.cache.misses == 0
    loaded = TrajectoryStore(store.engine).get(trajectory_id)
    for name in ("frames", "actions", "proprio", "change", "change_sum", "object_state", "predicted_reward"):
        assert getattr(cached, name).dtype == getattr(loaded, name).dtype, name
        np.testing.assert_array_equal(getattr(cached, name), getattr(loaded, name), err_msg=name)
    assert (cached.events, cached.info, cached.phase) == (loaded.events, loaded.info, loaded.phase)
    assert original.frames.flags.writeable


def test_concurrent_appends_of_one_index_store_one_and_refuse_the_others(store, run, rng):
    # On SQLite the writers queue; on PostgreSQL both check at once, and the unique index decides.
    import threading

    records = [make_trajectory(rng, steps=3) for _ in range(4)]
    start, outcomes = threading.Barrier(len(records)), []

    def append(record) -> None:
        start.wait()
        try:
            outcomes.append(store.append(run.id, 0, record))
        except DuplicateTrajectoryError as error:
            outcomes.append(error)

    threads = [threading.Thread(target=append, args=(record,)) for record in records]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    stored = [outcome for outcome in outcomes if isinstance(outcome, int)]
    assert len(outcomes) == len(records) and len(stored) == 1, outcomes
    assert all("already has trajectory 0" in str(outcome) for outcome in outcomes if outcome not in stored)
    assert store.count(run.id) == 1 and store.load(run.id, 0).frames.shape[0] == 4
