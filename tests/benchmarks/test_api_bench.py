"""The API's label bench against a live ``alan serve`` on PostgreSQL (``alan bench --db-url``); on SQLite,
tests/benchmarks/test_bench.py runs it inside the whole bench."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from benchmarks.api import ApiBench, measure_api_labels, summarize


@pytest.mark.parametrize("db_url", ["postgresql"], indirect=True)
def test_label_bench_on_postgresql_checks_what_it_stored(tmp_path, db_url):
    engine = sa.create_engine(sa.make_url(db_url).set(database="postgres"))
    try:
        with engine.connect() as connection:
            before = set(connection.exec_driver_sql("SELECT datname FROM pg_database").scalars())
    finally:
        engine.dispose()
    figures = measure_api_labels(ApiBench(clients=3, requests_per_client=4, trajectories=3, open_seconds=0,
                                          repeats=2), tmp_path, db_url=db_url)
    assert figures["api_requests"] == 12 and figures["api_label_requests_per_s"] > 0, figures
    assert figures["api_repeats"] == 2 and figures["api_label_requests_per_s_worst"] <= figures["api_label_requests_per_s"]
    for repeat in range(2):
        assert (tmp_path / f"repeat-{repeat}").is_dir()
        assert not (tmp_path / f"repeat-{repeat}" / "alan.db").exists(), "the server wrote into PostgreSQL, not SQLite"
    engine = sa.create_engine(sa.make_url(db_url).set(database="postgres"))
    try:
        with engine.connect() as connection:
            after = set(connection.exec_driver_sql("SELECT datname FROM pg_database").scalars())
    finally:
        engine.dispose()
    assert after == before, "the bench's scratch database was dropped"


def test_the_figures_are_the_repeats_medians_with_each_goals_worst_repeat():
    runs = [{"api_label_open_p99_ms": p99, "api_label_requests_per_s": rate, "api_label_p50_ms": p50,
             "api_server_peak_rss_mb": rss}
            for p99, rate, p50, rss in [(12.0, 900.0, 40.0, 300.0), (25.0, 580.0, 60.0, 340.0), (15.0, 700.0, 50.0, 320.0)]]
    figures = summarize(runs)
    assert figures["api_label_open_p99_ms"] == 15.0 and figures["api_label_open_p99_ms_worst"] == 25.0
    assert figures["api_label_requests_per_s"] == 700.0 and figures["api_label_requests_per_s_worst"] == 580.0
    assert figures["api_label_p50_ms"] == 50.0 and "api_label_p50_ms_worst" not in figures, "no goal on it"
    assert figures["api_server_peak_rss_mb"] == 340.0 and figures["api_repeats"] == 3.0
