"""Labels: set operators' verdicts on trajectories (one or a group in one transaction, keeping history),
read current labels and history."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any, cast

import sqlalchemy as sa
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session
from sqlalchemy.orm.util import identity_key

from storage.db import dialect_insert, rows_affected
from storage.models import Label, LabelRevision, Trajectory, utcnow

# The tables themselves: the writes go through Core, which costs less per row than the ORM's unit of work.
LABELS = cast(sa.Table, Label.__table__)
REVISIONS = cast(sa.Table, LabelRevision.__table__)


@dataclass(frozen=True)
class LabelWrite:
    """One labeller's verdict on one trajectory, as ``set_labels`` takes it."""

    trajectory_id: int
    labeller: str
    success: bool
    note: str = ""


def set_label(session: Session, trajectory_id: int, labeller: str, success: bool, note: str = "") -> Label:
    """Make ``success`` (with ``note``) the current label of ``labeller`` on the trajectory.

    The previous current label of that labeller, if any, is replaced; every call is kept as a revision.
    Raises KeyError when the trajectory does not exist.
    """
    return set_labels(session, [LabelWrite(trajectory_id, labeller, bool(success), note)])[0]


def _label_upsert(session: Session) -> sa.Insert:
    """The current labels' upsert for the session's dialect, built once: a statement made anew per group cost the
    label writer about a tenth of its time in building its excluded columns and its cache key."""
    name = session.get_bind().dialect.name
    statement = _UPSERTS.get(name)
    if statement is None:
        insert = dialect_insert(session, LABELS)
        statement = _UPSERTS[name] = insert.on_conflict_do_update(
            index_elements=[Label.trajectory_id, Label.labeller],
            set_={"success": insert.excluded.success, "note": insert.excluded.note,
                  "updated_at": insert.excluded.updated_at},
        ).returning(Label.trajectory_id, Label.labeller, Label.id, Label.created_at)
    return statement


_UPSERTS: dict[str, sa.Insert] = {}


def set_labels(session: Session, writes: Sequence[LabelWrite]) -> list[Label]:
    """Apply ``writes`` in order in one short transaction; the current label each write leaves (the last write
    of a (trajectory, labeller) pair wins, every write is kept as a revision).

    Two statements whatever the count (one on PostgreSQL, ``_ONE_STATEMENT``): the current labels are upserted first (``ON CONFLICT`` on the
    pair, which SQLite and PostgreSQL both have; PostgreSQL refuses one pair twice in one statement, so
    only each pair's last write goes in), so that on PostgreSQL the row locks they take order concurrent
    writers of a pair and their revisions follow in that order. The pairs go in sorted, so that two
    transactions lock the pairs they share in the same order: on PostgreSQL two groups in opposite orders
    would otherwise deadlock (one of them aborted after ``deadlock_timeout``). The trajectories' existence is
    the foreign key's to check: raises KeyError (and writes nothing) when one does not exist.
    """
    if not writes:
        return []
    now = utcnow()
    if session.get_bind().dialect.name == "postgresql":
        return _set_labels_in_one_statement(session, writes, now)
    latest = {(write.trajectory_id, write.labeller): write for write in writes}
    last = {pair: latest[pair] for pair in sorted(latest)}
    try:
        stored = session.execute(_label_upsert(session), [
            {"trajectory_id": trajectory_id, "labeller": labeller, "success": bool(write.success), "note": write.note,
             "created_at": now, "updated_at": now}
            for (trajectory_id, labeller), write in last.items()
        ]).all()
        session.execute(sa.insert(REVISIONS), [
            {"trajectory_id": write.trajectory_id, "labeller": write.labeller, "success": bool(write.success),
             "note": write.note, "created_at": now}
            for write in writes
        ])
        session.commit()
    except IntegrityError as error:
        raise _refused(session, writes) from error
    return _labels_left(session, writes, stored, now)


# PostgreSQL: the group in one statement, so one round trip on a connection in autocommit (the statement is its
# own transaction) instead of BEGIN, two statements and COMMIT; measured 4-5x less per group beside a loaded
# machine's other work (docs/server.md). Each pair's last write is upserted in sorted order (so two groups
# lock shared pairs in one order), and the revisions read the upsert's rows, so they are written after its row
# locks are held, in the order of the writes.
_ONE_STATEMENT = """
WITH incoming (ordinal, trajectory_id, labeller, success, note) AS (VALUES {rows}),
up AS (
    INSERT INTO labels (trajectory_id, labeller, success, note, created_at, updated_at)
    SELECT DISTINCT ON (trajectory_id, labeller) trajectory_id, labeller, success, note, :now, :now
    FROM incoming ORDER BY trajectory_id, labeller, ordinal DESC
    ON CONFLICT (trajectory_id, labeller) DO UPDATE
        SET success = excluded.success, note = excluded.note, updated_at = excluded.updated_at
    RETURNING trajectory_id, labeller, id, created_at),
revisions AS (
    INSERT INTO label_revisions (trajectory_id, labeller, success, note, created_at)
    SELECT incoming.trajectory_id, incoming.labeller, incoming.success, incoming.note, :now
    FROM incoming JOIN up ON up.trajectory_id = incoming.trajectory_id AND up.labeller = incoming.labeller
    ORDER BY incoming.ordinal)
SELECT trajectory_id, labeller, id, created_at FROM up
"""


def _set_labels_in_one_statement(session: Session, writes: Sequence[LabelWrite], now: datetime) -> list[Label]:
    rows = ", ".join(f"({n}, CAST(:t{n} AS INTEGER), CAST(:l{n} AS VARCHAR), CAST(:s{n} AS BOOLEAN), CAST(:n{n} AS TEXT))"
                     for n in range(len(writes)))
    parameters: dict[str, object] = {"now": now}
    for n, write in enumerate(writes):
        parameters.update({f"t{n}": write.trajectory_id, f"l{n}": write.labeller, f"s{n}": bool(write.success),
                           f"n{n}": write.note})
    # A session that has not begun takes an autocommit connection; one inside a transaction runs the statement
    # in it, and commits it, as the two-statement path does.
    options = {} if session.in_transaction() else {"isolation_level": "AUTOCOMMIT"}
    try:
        stored = session.connection(execution_options=options).execute(
            sa.text(_ONE_STATEMENT.format(rows=rows)), parameters).all()
        session.commit()
    except IntegrityError as error:
        raise _refused(session, writes) from error
    return _labels_left(session, writes, stored, now)


def _refused(session: Session, writes: Sequence[LabelWrite]) -> KeyError:
    """The foreign key refused the group (nothing was written): roll back and name its trajectories."""
    session.rollback()
    return KeyError(f"no trajectory among {sorted({write.trajectory_id for write in writes})}")


def _labels_left(session: Session, writes: Sequence[LabelWrite], stored: Sequence[Any],
                 now: datetime) -> list[Label]:
    """The current label each write leaves, from the upsert's (trajectory, labeller, id, created_at) rows."""
    rows = {(trajectory_id, labeller): (label_id, created_at) for trajectory_id, labeller, label_id, created_at in stored}
    # The statements went around the ORM: an instance of these labels the session already holds is stale.
    for label_id, _ in rows.values():
        held = session.identity_map.get(identity_key(Label, label_id))
        if held is not None:
            session.expire(held)
    labels = []
    for write in writes:
        label_id, created_at = rows[(write.trajectory_id, write.labeller)]
        labels.append(Label(id=label_id, trajectory_id=write.trajectory_id, labeller=write.labeller,
                            success=bool(write.success), note=write.note, created_at=created_at, updated_at=now))
    return labels


def current_labels(session: Session, trajectory_id: int) -> list[Label]:
    """The current label of each labeller on the trajectory, by labeller name."""
    return list(
        session.scalars(sa.select(Label).where(Label.trajectory_id == trajectory_id).order_by(Label.labeller))
    )


def get_label(session: Session, trajectory_id: int, labeller: str) -> Label | None:
    return session.scalar(
        sa.select(Label).where(Label.trajectory_id == trajectory_id, Label.labeller == labeller)
    )


def label_history(session: Session, trajectory_id: int, labeller: str | None = None) -> list[LabelRevision]:
    """Every label given on the trajectory (by ``labeller`` when given), oldest first."""
    query = sa.select(LabelRevision).where(LabelRevision.trajectory_id == trajectory_id)
    if labeller is not None:
        query = query.where(LabelRevision.labeller == labeller)
    return list(session.scalars(query.order_by(LabelRevision.id)))


def run_labels(session: Session, run_id: int, labeller: str | None = None) -> list[Label]:
    """Current labels on the run's trajectories, by trajectory index then labeller."""
    query = (
        sa.select(Label)
        .join(Trajectory, Label.trajectory_id == Trajectory.id)
        .where(Trajectory.run_id == run_id)
    )
    if labeller is not None:
        query = query.where(Label.labeller == labeller)
    return list(session.scalars(query.order_by(Trajectory.index, Label.labeller)))


def delete_label(session: Session, trajectory_id: int, labeller: str) -> bool:
    """Withdraw the labeller's current label (its revisions stay in the history); False when there was none."""
    deleted = rows_affected(
        session, sa.delete(Label).where(Label.trajectory_id == trajectory_id, Label.labeller == labeller)
    )
    session.commit()
    return bool(deleted)
