"""The migrations build exactly the models' schema, and the engine is configured as promised."""

from __future__ import annotations

import io

import pytest
import sqlalchemy as sa
from alembic import command
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from alembic.script import ScriptDirectory

from storage import crud, db
from storage.db import alembic_config, make_engine, upgrade
from storage.models import Base

HEAD = ScriptDirectory.from_config(alembic_config()).get_current_head()
SQLITE_ONLY = pytest.mark.parametrize("db_url", ["sqlite"], indirect=True)
POSTGRESQL_ONLY = pytest.mark.parametrize("db_url", ["postgresql"], indirect=True)


def test_migrated_database_matches_models(engine):
    with engine.connect() as connection:
        context = MigrationContext.configure(connection, opts={"compare_type": True})
        assert compare_metadata(context, Base.metadata) == []
        assert connection.exec_driver_sql("SELECT version_num FROM alembic_version").scalar_one() == HEAD == "0003"


def test_upgrade_twice_is_a_no_op(engine):
    upgrade(engine)
    with engine.connect() as connection:
        tables = set(sa.inspect(connection).get_table_names())
    assert set(Base.metadata.tables) <= tables


@SQLITE_ONLY
def test_sqlite_pragmas(engine, tmp_path):
    assert engine.url.render_as_string() == f"sqlite:///{tmp_path / 'alan.db'}"
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar_one() == "wal"
        assert connection.exec_driver_sql("PRAGMA foreign_keys").scalar_one() == 1
        assert connection.exec_driver_sql("PRAGMA busy_timeout").scalar_one() == 30_000


def test_db_url_override(tmp_path, monkeypatch):
    from server.settings import Settings

    url = f"sqlite:///{tmp_path / 'elsewhere.db'}"
    monkeypatch.setenv("ALAN_DB_URL", url)
    assert Settings.from_env().database_url == url
    engine = make_engine(url)
    upgrade(engine)
    assert (tmp_path / "elsewhere.db").exists()
    engine.dispose()


def test_migrations_render_for_postgresql():
    config = alembic_config()
    config.set_main_option("sqlalchemy.url", "postgresql://lab@localhost/alan")
    output = io.StringIO()
    config.output_buffer = output
    command.upgrade(config, "head", sql=True)
    sql = output.getvalue()
    for table in Base.metadata.tables:
        assert f"CREATE TABLE {table} " in sql, table
    assert "TIMESTAMP WITH TIME ZONE" in sql and "BYTEA" in sql
    assert "sqlite" not in sql.lower()


@POSTGRESQL_ONLY
def test_postgresql_gets_its_own_types_and_no_sqlite_settings(engine):
    with engine.connect() as connection:
        columns = {(row[0], row[1]): row[2] for row in connection.exec_driver_sql(
            "SELECT table_name, column_name, data_type FROM information_schema.columns WHERE table_schema = 'public'")}
        assert connection.exec_driver_sql("SELECT version_num FROM alembic_version").scalar_one() == HEAD
    assert columns[("frames", "png")] == "bytea"
    assert columns[("runs", "created_at")] == "timestamp with time zone"
    assert columns[("runs", "config")] == "json" and columns[("labels", "success")] == "boolean"
    # PostgreSQL's writers take row locks: its transactions begin as the driver begins them, with no writer lock.
    assert not sa.event.contains(engine, "begin", db._begin_sqlite)
    assert not sa.event.contains(engine, "connect", db._configure_sqlite)


def test_ids_are_never_reused(sessions):
    for make in (
        lambda session: crud.create_run(session, kitchen="kitchen1", target="cabinet", method="alan", preset="smoke"),
        lambda session: crud.create_job(session, "segmenter"),
    ):
        with sessions() as session:
            first = make(session)
            session.delete(first)
            session.commit()
            assert make(session).id > first.id, type(first).__name__


@SQLITE_ONLY
def test_sqlite_tables_say_autoincrement(engine):
    # Autogenerate does not compare AUTOINCREMENT, so check the migrated tables themselves.
    with engine.connect() as connection:
        for table in ("runs", "trajectories", "goals", "jobs"):
            sql = connection.exec_driver_sql(
                "SELECT sql FROM sqlite_master WHERE name = ?", (table,)
            ).scalar_one()
            assert "AUTOINCREMENT" in sql, table


def test_urls_with_percent_signs():
    # A PostgreSQL socket path is URL-quoted ("?host=%2Ftmp"); ConfigParser would try to interpolate it.
    url = "sqlite:////tmp/lab.db?uri=true&vfs=a%2Fb"
    assert alembic_config(sa.create_engine(url)).get_main_option("sqlalchemy.url") == url


def _insert_old_run(connection: sa.Connection, now: str) -> None:
    """A finished run as an older revision stores it: raw SQL, since the models describe the newest one."""
    connection.exec_driver_sql(
        "INSERT INTO runs (name, kitchen, target, method, preset, seed, config, status, progress, created_at, "
        f"updated_at) VALUES ('old', 'kitchen1', 'cabinet', 'alan', 'smoke', 0, '{{}}', 'finished', 1, '{now}', '{now}')")


def test_the_robot_migration_copies_each_weights_version_out_of_info(tmp_path):
    """0002 adds ``robot`` and ``weights_version``; a trajectory stored under 0001 keeps its version (from info)."""
    engine = make_engine(f"sqlite:///{tmp_path / 'old.db'}")
    upgrade(engine, "0001")
    now = "2026-12-15 00:00:00"
    with engine.begin() as connection:
        _insert_old_run(connection, now)
        for index, info in enumerate(('{"weights_version": 3}', '{}')):
            connection.exec_driver_sql(
                "INSERT INTO trajectories (run_id, \"index\", phase, length, height, width, change_total, success, "
                f"events, info, created_at) VALUES (1, {index}, 'explore', 5, 64, 64, 0, 0, '{{}}', '{info}', '{now}')")
    upgrade(engine)
    with engine.connect() as connection:
        rows = connection.exec_driver_sql('SELECT "index", robot, weights_version FROM trajectories ORDER BY "index"').all()
    assert [tuple(row) for row in rows] == [(0, None, 3), (1, None, None)]
    engine.dispose()


def test_the_attribution_migration_keeps_older_rows_with_no_operator(tmp_path):
    """0003 adds ``operator`` to runs, goals and jobs; what was stored under 0002 keeps NULL (never recorded)."""
    engine = make_engine(f"sqlite:///{tmp_path / 'old.db'}")
    upgrade(engine, "0002")
    now = "2026-12-18 00:00:00"
    with engine.begin() as connection:
        _insert_old_run(connection, now)
        connection.exec_driver_sql(
            "INSERT INTO goals (name, kitchen, target, source, image_png, created_at) "
            f"VALUES ('door', 'kitchen1', 'cabinet', 'uploaded', x'00', '{now}')")
        connection.exec_driver_sql(
            "INSERT INTO jobs (kind, params, run_id, status, progress, message, created_at) "
            f"VALUES ('explore', '{{}}', 1, 'finished', 1, 'done', '{now}')")
    upgrade(engine)
    with engine.connect() as connection:
        for table in ("runs", "goals", "jobs"):
            assert connection.exec_driver_sql(f"SELECT id, operator FROM {table}").all() == [(1, None)], table
            indexes = {index["name"] for index in sa.inspect(connection).get_indexes(table)}
            assert f"ix_{table}_operator" in indexes, table
    command.downgrade(alembic_config(engine), "0002")  # and back, the rows kept
    with engine.connect() as connection:
        for table in ("runs", "goals", "jobs"):
            assert "operator" not in {column["name"] for column in sa.inspect(connection).get_columns(table)}, table
            assert connection.exec_driver_sql(f"SELECT count(*) FROM {table}").scalar_one() == 1, table
    engine.dispose()


def test_processes_starting_at_once_migrate_one_after_the_other(db_url):
    # Each start (the lab, a CLI command, a cluster's worker) upgrades with its own engine.
    import threading

    engines = [make_engine(db_url) for _ in range(4)]
    start, errors = threading.Barrier(len(engines)), []

    def migrate(engine: sa.Engine) -> None:
        try:
            start.wait()
            upgrade(engine)
        except Exception as error:  # noqa: BLE001 - collected and asserted empty below
            errors.append(error)

    threads = [threading.Thread(target=migrate, args=(engine,)) for engine in engines]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    try:
        assert errors == [], errors
        with engines[0].connect() as connection:
            assert connection.exec_driver_sql("SELECT version_num FROM alembic_version").all() == [(HEAD,)]
            assert set(Base.metadata.tables) <= set(sa.inspect(connection).get_table_names())
    finally:
        for engine in engines:
            engine.dispose()


def test_a_plain_postgresql_url_gets_psycopg_3():
    for url in ("postgresql://lab@db.internal/alan", "postgresql+psycopg://lab@db.internal:5433/alan"):
        engine = make_engine(url)  # no connection is made until one is asked for
        assert (engine.dialect.name, engine.dialect.driver) == ("postgresql", "psycopg"), url
        assert not sa.event.contains(engine, "begin", db._begin_sqlite)
        engine.dispose()
