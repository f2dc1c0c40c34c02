"""benchmarks/goal_probe.py: goal features ranked on candidate sets that no method made (docs/science.md §37)."""

from __future__ import annotations

import json

import pytest

from benchmarks.goal_probe import main, probe_rows


def test_the_cabinet_experts_openings_rank_first_under_change():
    rows = probe_rows("kitchen1", "cabinet", 20, ["change@32", "change@64", "pixels"],
                      random=3, noisy=2, noise=0.0, image_size=64)
    assert [row["features"] for row in rows] == ["change@32", "change@64", "pixels"]
    for row in rows:
        assert row["trajectories"] == 5
        # The noiseless expert opens the door from every reset; random actions do not, in 20 steps from rest
        assert row["successes"] == 2, row
        ranks = [int(rank) for rank in row["success_ranks"].split()]
        assert len(ranks) == 2 and ranks[0] == row["best_success_rank"]
        assert row["hit"] == int(ranks[0] <= 2)
        assert "noisy_expert" in row["top1"] or "random" in row["top1"]
    change = {row["features"]: row for row in rows}
    assert change["change@32"]["hit"] == change["change@64"]["hit"] == 1, rows


def test_json_rows_and_a_bad_object(capsys):
    with pytest.raises(SystemExit, match="KITCHEN/TARGET"):
        main(["knife"])
    assert main(["kitchen1/knife", "--seeds", "20", "--features", "change@32", "--random", "1", "--noisy", "1",
                 "--size", "64", "--json"]) == 0
    (row,) = (json.loads(line) for line in capsys.readouterr().out.splitlines())
    assert (row["target"], row["features"], row["trajectories"]) == ("knife", "change@32", 2)


def test_an_open_handed_expert_reaches_the_knife_but_does_not_lift_it():
    (row,) = probe_rows("kitchen1", "knife", 20, ["change@32"], random=0, noisy=0, open_hand=2, noise=0.0,
                        image_size=64)
    assert (row["trajectories"], row["successes"]) == (2, 0), row
    assert "open_expert" in row["top1"] and row["hit"] == 0


def test_a_continual_set_starts_where_the_last_trajectory_left_the_knife():
    # The noiseless expert lifts the knife from rest; the arm's reset lets it fall, so the next trajectory of a
    # continual set starts with the knife away from rest, while in a fresh-reset set every start is at rest
    rows = {continual: probe_rows("kitchen1", "knife", 20, ["change@32", "change@32:own", "change@32:rest"],
                                  random=0, noisy=2,
                                  noise=0.0, image_size=64, continual=continual) for continual in (False, True)}

    def starts(row):
        return [float(top.rsplit("start ", 1)[1].rstrip(")")) for top in (row["top1"], row["top2"])]

    for row in rows[False]:
        assert (row["continual"], row["successes"], row["success_offsets"]) == (0, 2, "0.000 0.000"), row
        assert starts(row) == [0.0, 0.0]
    for row in rows[True]:
        assert (row["continual"], row["trajectories"]) == (1, 2), row
        assert sorted(starts(row))[0] == 0.0 and sorted(starts(row))[1] > 0.05, row
    assert [row["features"] for row in rows[True]] == ["change@32", "change@32:own", "change@32:rest"]
    # From fresh resets at rest, every start is the trial's kitchen: the three references rank alike
    assert len({row["success_ranks"] for row in rows[False]}) == 1, rows[False]
    assert len({row["top1"].split(" (")[0] for row in rows[False]}) == 1, rows[False]  # the same trajectory first
    for bad in ("pixels:own", "change@32:elsewhere"):
        with pytest.raises(SystemExit, match="start frame"):
            probe_rows("kitchen1", "knife", 20, [bad], random=1, noisy=0, image_size=64)
