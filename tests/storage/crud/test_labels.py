"""Labels: one current label per labeller per trajectory, the full history, withdrawal."""

from __future__ import annotations

import pytest

from storage import crud
from tests.storage.factories import make_trajectory


@pytest.fixture
def trajectory_id(store, run, rng):
    return store.append(run.id, 0, make_trajectory(rng))


def test_current_label_replaces_and_history_keeps(session, sessions, trajectory_id):
    crud.set_label(session, trajectory_id, "ada", True, note="drawer opened")
    crud.set_label(session, trajectory_id, "bob", False)
    relabel = crud.set_label(session, trajectory_id, "ada", False, note="it bounced back")
    with sessions() as other:
        current = crud.current_labels(other, trajectory_id)
        assert [(label.labeller, label.success, label.note) for label in current] == [
            ("ada", False, "it bounced back"),
            ("bob", False, ""),
        ]
        assert current[0].id == relabel.id and current[0].updated_at >= current[0].created_at
        history = crud.label_history(other, trajectory_id)
        assert [(r.labeller, r.success, r.note) for r in history] == [
            ("ada", True, "drawer opened"),
            ("bob", False, ""),
            ("ada", False, "it bounced back"),
        ]
        assert [r.success for r in crud.label_history(other, trajectory_id, labeller="ada")] == [True, False]


def test_get_and_delete(session, trajectory_id):
    assert crud.get_label(session, trajectory_id, "ada") is None
    crud.set_label(session, trajectory_id, "ada", True)
    assert crud.get_label(session, trajectory_id, "ada").success is True
    assert crud.delete_label(session, trajectory_id, "ada")
    assert not crud.delete_label(session, trajectory_id, "ada")
    assert crud.current_labels(session, trajectory_id) == []
    assert len(crud.label_history(session, trajectory_id)) == 1


def test_run_labels(session, store, run, rng, trajectory_id):
    second = store.append(run.id, 1, make_trajectory(rng))
    crud.set_label(session, second, "ada", True)
    crud.set_label(session, trajectory_id, "bob", True)
    crud.set_label(session, trajectory_id, "ada", False)
    assert [(label.trajectory_id, label.labeller) for label in crud.run_labels(session, run.id)] == [
        (trajectory_id, "ada"),
        (trajectory_id, "bob"),
        (second, "ada"),
    ]
    assert [label.trajectory_id for label in crud.run_labels(session, run.id, labeller="bob")] == [
        trajectory_id
    ]


def test_label_on_missing_trajectory(session):
    with pytest.raises(KeyError):
        crud.set_label(session, 424242, "ada", True)


def test_a_group_of_writes_is_applied_in_order(session, sessions, store, run, rng, trajectory_id):
    other = store.append(run.id, 1, make_trajectory(rng))
    Write = crud.LabelWrite
    labels = crud.set_labels(session, [Write(trajectory_id, "ada", True, "1"), Write(other, "ada", True, "2"),
                                       Write(trajectory_id, "ada", False, "3"), Write(trajectory_id, "bob", True, "4")])
    assert [(label.trajectory_id, label.labeller, label.note) for label in labels] == [
        (trajectory_id, "ada", "1"), (other, "ada", "2"), (trajectory_id, "ada", "3"), (trajectory_id, "bob", "4")]
    assert labels[0].id == labels[2].id  # one current label per pair
    with sessions() as reader:
        assert [(label.labeller, label.note) for label in crud.current_labels(reader, trajectory_id)] == [
            ("ada", "3"), ("bob", "4")]
        assert [revision.note for revision in crud.label_history(reader, trajectory_id)] == ["1", "3", "4"]


def test_a_group_naming_a_missing_trajectory_writes_nothing(session, sessions, trajectory_id):
    with pytest.raises(KeyError):
        crud.set_labels(session, [crud.LabelWrite(trajectory_id, "ada", True), crud.LabelWrite(424242, "ada", True)])
    with sessions() as reader:
        assert crud.current_labels(reader, trajectory_id) == [] and crud.label_history(reader, trajectory_id) == []


def test_a_label_the_session_already_holds_is_refreshed(session, trajectory_id):
    crud.set_label(session, trajectory_id, "ada", True)
    held = crud.get_label(session, trajectory_id, "ada")
    crud.set_label(session, trajectory_id, "ada", False)
    assert held.success is False and crud.get_label(session, trajectory_id, "ada").success is False
