"""The tests' own PostgreSQL server: its programs are found where Debian puts them, and it serves the lab."""

from __future__ import annotations

import pytest
import sqlalchemy as sa

from benchmarks import postgres
from benchmarks.postgres import PostgresMissing, find_bin_dir


def test_the_server_programs_are_found_on_the_path_or_under_debians_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.setattr(postgres, "DEBIAN_BIN", tmp_path / "lib")
    with pytest.raises(PostgresMissing, match="apt-get install postgresql"):
        find_bin_dir()
    for version in ("9", "15"):
        programs = tmp_path / "lib" / version / "bin"
        programs.mkdir(parents=True)
        for name in ("initdb", "pg_ctl"):
            (programs / name).write_text("#!/bin/sh\n")
            (programs / name).chmod(0o755)
    assert find_bin_dir() == tmp_path / "lib" / "15" / "bin"
    monkeypatch.setenv("PATH", str(tmp_path / "lib" / "9" / "bin"))
    assert find_bin_dir() == tmp_path / "lib" / "9" / "bin"


@pytest.mark.parametrize("db_url", ["postgresql"], indirect=True)
def test_each_test_gets_an_empty_database_of_its_own(db_url, postgres_server):
    engine = sa.create_engine(db_url)
    try:
        with engine.connect() as connection:
            assert connection.exec_driver_sql("SHOW fsync").scalar_one() == "off"
            assert sa.inspect(connection).get_table_names() == []
            name = connection.exec_driver_sql("SELECT current_database()").scalar_one()
    finally:
        engine.dispose()
    assert name.startswith("test_") and name != "postgres"
    assert sa.make_url(db_url).port == postgres_server.port
