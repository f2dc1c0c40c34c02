"""``alan operator``: tokens made on the command line work."""

from __future__ import annotations

import gc
import warnings
from dataclasses import replace

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.cli import main


@pytest.fixture
def cli_settings(cli_settings, db_url, monkeypatch):
    """The commands and the lab on SQLite and on PostgreSQL (``ALAN_DB_URL``)."""
    monkeypatch.setenv("ALAN_DB_URL", db_url)
    return replace(cli_settings, db_url=db_url)


def test_operator_add_prints_a_token_that_authenticates(cli_settings, capsys):
    settings = cli_settings
    assert main(["operator", "add", "alice"]) == 0
    added = capsys.readouterr()
    token = added.out.strip()
    assert len(token) >= 40 and token not in added.err
    assert main(["operator", "add", "alice"]) == 1
    assert "already exists" in capsys.readouterr().err
    with TestClient(create_app(settings)) as client:
        me = client.get("/api/operators/me", headers={"Authorization": f"Bearer {token}"})
        assert me.status_code == 200 and me.json()["name"] == "alice"
    assert not settings.token_path.exists(), "the first-start token is only made when there is no operator yet"
    assert main(["operator", "list"]) == 0
    listed = capsys.readouterr().out
    assert "alice" in listed and token not in listed


def test_operator_commands_leave_no_connection_open(cli_settings, capsys):
    """Both commands dispose their engine, even when ``add`` is refused: nothing is left for the collector."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["operator", "add", "bob"]) == 0
        assert main(["operator", "add", "bob"]) == 1
        assert main(["operator", "list"]) == 0
        gc.collect()
    assert not [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)]
    assert "bob" in capsys.readouterr().out
