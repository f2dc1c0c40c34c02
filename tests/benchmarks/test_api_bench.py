"""The API's label bench against a live ``alan serve`` on PostgreSQL (``alan bench --db-url``); on SQLite,
tests/benchmarks/test_bench.py runs it inside the whole bench."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from benchmarks.api import ApiBench, measure_api_labels


@pytest.mark.parametrize("db_url", ["postgresql"], indirect=True)
def test_label_bench_on_postgresql_checks_what_it_stored(tmp_path, db_url):
    engine = sa.create_engine(sa.make_url(db_url).set(database="postgres"))
    try:
        with engine.connect() as connection:
            before = set(connection.exec_driver_sql("SELECT datname FROM pg_database").scalars())
    finally:
        engine.dispose()
    figures = measure_api_labels(ApiBench(clients=3, requests_per_client=4, trajectories=3, open_seconds=0),
                                 tmp_path, db_url=db_url)
    assert figures["api_requests"] == 12 and figures["api_label_requests_per_s"] > 0, figures
    assert not (tmp_path / "alan.db").exists(), "the server wrote into PostgreSQL, not a SQLite file"
    engine = sa.create_engine(sa.make_url(db_url).set(database="postgres"))
    try:
        with engine.connect() as connection:
            after = set(connection.exec_driver_sql("SELECT datname FROM pg_database").scalars())
    finally:
        engine.dispose()
    assert after == before, "the bench's scratch database was dropped"
