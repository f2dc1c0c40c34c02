"""Listing trajectories: filters by run, method, phase, labelled, oracle success; ordering; pagination."""

from __future__ import annotations

from storage import crud
from storage.crud import TrajectoryFilter
from tests.storage.factories import make_trajectory


def populate(session, store, rng):
    alan = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke")
    ec = crud.create_run(session, kitchen="kitchen1", target="cabinet", method="ec", preset="smoke")
    ids = {}
    for index in range(6):
        phase = "random" if index < 2 else "explore"
        ids["alan", index] = store.append(
            alan.id, index, make_trajectory(rng, success=index % 3 == 0, phase=phase)
        )
    for index in range(3):
        ids["ec", index] = store.append(ec.id, index, make_trajectory(rng, success=index == 1))
    return alan, ec, ids


def listed(session, where=TrajectoryFilter(), **kwargs):
    return [row.id for row in crud.list_trajectories(session, where, **kwargs)]


def test_filters(session, store, rng):
    alan, ec, ids = populate(session, store, rng)
    assert listed(session) == [ids["alan", i] for i in range(6)] + [ids["ec", i] for i in range(3)]
    assert listed(session, TrajectoryFilter(run_id=ec.id)) == [ids["ec", i] for i in range(3)]
    assert listed(session, TrajectoryFilter(method="ec")) == [ids["ec", i] for i in range(3)]
    assert listed(session, TrajectoryFilter(run_id=alan.id, phase="random")) == [
        ids["alan", 0],
        ids["alan", 1],
    ]
    assert listed(session, TrajectoryFilter(success=True)) == [ids["alan", 0], ids["alan", 3], ids["ec", 1]]
    assert crud.count_trajectories(session, TrajectoryFilter(success=False)) == 6


def test_labelled_filter(session, store, rng):
    alan, _, ids = populate(session, store, rng)
    crud.set_label(session, ids["alan", 1], "ada", True)
    crud.set_label(session, ids["alan", 2], "bob", False)
    on_alan = TrajectoryFilter(run_id=alan.id, labelled=True)
    assert listed(session, on_alan) == [ids["alan", 1], ids["alan", 2]]
    assert listed(session, TrajectoryFilter(run_id=alan.id, labelled=True, labeller="ada")) == [
        ids["alan", 1]
    ]
    not_by_ada = TrajectoryFilter(run_id=alan.id, labelled=False, labeller="ada")
    assert listed(session, not_by_ada) == [ids["alan", i] for i in (0, 2, 3, 4, 5)]
    assert crud.count_trajectories(session, TrajectoryFilter(labelled=False)) == 7


def test_ordering_and_pagination(session, store, rng):
    alan, _, ids = populate(session, store, rng)
    where = TrajectoryFilter(run_id=alan.id)
    pages = [listed(session, where, offset=offset, limit=4) for offset in (0, 4)]
    assert pages == [[ids["alan", i] for i in range(4)], [ids["alan", 4], ids["alan", 5]]]
    by_change = crud.list_trajectories(session, where, order="change")
    totals = [row.change_total for row in by_change]
    assert totals == sorted(totals, reverse=True) and len(totals) == 6
    assert listed(session, where, order="newest") == [ids["alan", i] for i in range(5, -1, -1)]


def test_summaries_match_objects_and_carry_a_labellers_verdict(session, store, rng):
    alan, _, ids = populate(session, store, rng)
    crud.set_label(session, ids["alan", 2], "ada", False)
    crud.set_label(session, ids["alan", 3], "ada", True)
    crud.set_label(session, ids["alan", 4], "bob", True)
    where = TrajectoryFilter(run_id=alan.id)
    rows = crud.list_trajectory_summaries(session, where, label_of="ada", order="change", limit=4)
    objects = crud.list_trajectories(session, where, order="change", limit=4)
    assert [row.id for row in rows] == [o.id for o in objects]
    for row, obj in zip(rows, objects, strict=True):
        expected = (obj.run_id, obj.index, obj.phase, obj.length, obj.change_total, obj.success, obj.event)
        assert (
            row.run_id,
            row.index,
            row.phase,
            row.length,
            row.change_total,
            row.success,
            row.event,
        ) == expected
    labels = {row.id: row.label for row in crud.list_trajectory_summaries(session, where, label_of="ada")}
    assert labels == {ids["alan", i]: {2: False, 3: True}.get(i) for i in range(6)}
    assert "label" not in crud.list_trajectory_summaries(session, where, limit=1)[0]._fields
