"""Is a lab database sound after a crash? The backend's own checks, and no row whose parent is gone."""

from __future__ import annotations

import sqlalchemy as sa

# (child table, its column, parent table): the foreign keys of the store whose orphans a crash could leave.
PARENTS = (
    ("frames", "trajectory_id", "trajectories"),
    ("trajectory_arrays", "trajectory_id", "trajectories"),
    ("labels", "trajectory_id", "trajectories"),
    ("label_revisions", "trajectory_id", "trajectories"),
    ("trajectories", "run_id", "runs"),
    ("metrics", "run_id", "runs"),
    ("checkpoints", "run_id", "runs"),
)


def integrity_problems(engine: sa.Engine) -> list[str]:
    """What is wrong with the database, empty when nothing: SQLite's ``integrity_check`` and
    ``foreign_key_check``; on PostgreSQL amcheck's ``bt_index_check`` of every index of the lab's tables
    (the structure the server's WAL replay must have left whole); on both, orphaned rows."""
    problems: list[str] = []
    with engine.connect() as connection:
        if engine.dialect.name == "sqlite":
            verdict = connection.exec_driver_sql("PRAGMA integrity_check").scalar_one()
            if verdict != "ok":
                problems.append(f"integrity_check: {verdict}")
            problems += [f"foreign_key_check: {row}" for row in connection.exec_driver_sql("PRAGMA foreign_key_check")]
        else:
            assert engine.dialect.name == "postgresql", engine.dialect.name
            connection.exec_driver_sql("CREATE EXTENSION IF NOT EXISTS amcheck")
            indexes = connection.exec_driver_sql(
                "SELECT c.oid, c.relname FROM pg_index i JOIN pg_class c ON c.oid = i.indexrelid "
                "JOIN pg_namespace n ON n.oid = c.relnamespace JOIN pg_am a ON a.oid = c.relam "
                "WHERE n.nspname = 'public' AND a.amname = 'btree'").all()
            assert indexes, "the lab's tables have indexes"
            for oid, name in indexes:
                try:
                    connection.exec_driver_sql("SELECT bt_index_check(%(oid)s::regclass, true)", {"oid": oid})
                except sa.exc.DBAPIError as error:
                    problems.append(f"bt_index_check({name}): {error.orig}")
                    connection.rollback()
            connection.commit()
        for child, column, parent in PARENTS:
            orphans = connection.exec_driver_sql(
                f"SELECT count(*) FROM {child} WHERE {column} IS NOT NULL "
                f"AND {column} NOT IN (SELECT id FROM {parent})").scalar_one()
            if orphans:
                problems.append(f"{orphans} rows of {child} whose {parent} row is gone")
    return problems
