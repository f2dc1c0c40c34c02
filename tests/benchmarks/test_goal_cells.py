"""benchmarks/goal_cells.py: how many change cells a captured goal sets against a trial's start."""

from __future__ import annotations

import json

import pytest

from benchmarks.goal_cells import main


def test_an_opened_door_sets_more_change_cells_than_a_lifted_knife(capsys):
    assert main(["kitchen1/knife", "kitchen1/cabinet", "--size", "64", "--json"]) == 0
    knife, cabinet = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert (knife["target"], cabinet["target"]) == ("knife", "cabinet")
    assert knife["of"] == cabinet["of"] == 32 * 32
    assert 0 < knife["cells"] < cabinet["cells"], (knife, cabinet)


def test_an_object_is_named_with_its_kitchen():
    with pytest.raises(SystemExit, match="KITCHEN/TARGET"):
        main(["knife"])
