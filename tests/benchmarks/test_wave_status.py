"""benchmarks/wave_status.py: where each run folder of a wave stands, from its store, its log and /proc."""

from __future__ import annotations

import os
import shutil
import sqlite3
import subprocess
import time
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest

from benchmarks import wave_status
from benchmarks.wave_status import folder_row, live_runs, main, pace


def test_a_finished_store_a_killed_log_and_a_folder_not_started(explored, tmp_path, capsys):
    _, _, _, _, data_dir = explored
    done = tmp_path / "cabinet-alan-0"
    done.mkdir()
    shutil.copy(data_dir / "alan.db", done / "alan.db")
    # A killed session leaves a progress bar without its newline before the next start line.
    (done / "log").write_text("2026-12-24T04:28:21Z start 07af3d3 \nrun 1: 3/4\r2026-12-24T06:45:39Z start 07af3d3 \n"
                              "run 1: 4/4\n2026-12-24T06:50:00Z exit 0\n")
    row = folder_row(done, {})
    # The fixture's run was explored by the loop itself, which leaves the run's status to its caller (the CLI).
    assert (row["status"], row["stored"], row["explored"], row["successes"]) == ("queued", "4/4", 2, 0)
    assert row["log"] == "exit 2026-12-24T06:50:00Z (0)" and row["process"] == "" and row["last_stored"]
    (done / "log").write_text("2026-12-24T04:28:21Z start 07af3d3 \nrun 1: 3/4\r2026-12-24T06:45:39Z start x\rrun 1")
    assert folder_row(done, {})["log"] == "start 2026-12-24T06:45:39Z"
    empty = tmp_path / "fridge-lexa-2"
    empty.mkdir()
    assert folder_row(empty, {})["status"] == "not started"
    assert main([str(done), str(empty)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split() == ["folder", "status", "stored", "explored", "successes", "last_stored", "per_hour",
                                "ends", "process", "log"]
    assert "queued" in lines[1] and "not started" in lines[2]
    with pytest.raises(SystemExit, match="not a folder"):
        main([str(tmp_path / "none")])


def test_live_runs_name_each_folders_process_and_its_niceness(tmp_path):
    folder = tmp_path / "knife-ec-0"
    folder.mkdir()
    process = subprocess.Popen(["sleep", "30"], env={**os.environ, "ALAN_DATA": str(folder)},
                               preexec_fn=lambda: os.nice(7))
    try:
        deadline = time.monotonic() + 10
        while folder.resolve() not in (live := live_runs()) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert live[folder.resolve()].startswith(f"pid {process.pid}, nice ")
        assert int(live[folder.resolve()].rsplit(" ", 1)[1]) >= 7
        assert folder_row(folder, live)["process"] == live[folder.resolve()]
    finally:
        process.kill()
        process.wait()


def test_a_fake_proc_with_a_parenthesised_command_and_an_autogroup(tmp_path):
    proc = tmp_path / "proc"
    stat = "41 (a (b) c) S 1 41 41 0 -1 0 0 0 0 0 0 0 0 0 20 3 1 0 1 0 0"  # nice (field 19) is 3
    for pid, environ, autogroup in (("41", b"PATH=/bin\0ALAN_DATA=/data/w/a\0", "/autogroup-7 nice 19\n"),
                                    ("42", b"PATH=/bin\0", None), ("43", b"ALAN_DATA=/data/w/b\0", None)):
        (proc / pid).mkdir(parents=True)
        (proc / pid / "environ").write_bytes(environ)
        (proc / pid / "stat").write_text(stat.replace("41 ", f"{pid} ", 1))
        if autogroup:
            (proc / pid / "autogroup").write_text(autogroup)
    (proc / "self").mkdir()
    assert live_runs(proc) == {Path("/data/w/a").resolve(): "pid 41, nice 19",
                               Path("/data/w/b").resolve(): "pid 43, nice 3"}


def test_the_pace_leaves_out_the_restart_and_says_when_the_run_ends():
    start = datetime(2026, 12, 24, 10, 0, tzinfo=UTC)
    # Stored 10 min after the start (loading), then one every 2 minutes: 30 an hour.
    times = [start + timedelta(minutes=10 + 2 * i) for i in range(4)]
    now = times[-1] + timedelta(minutes=1)
    assert pace(times, 60, now) == ("30.0", "2026-12-24 12:17")
    assert pace(times, 0, now) == ("30.0", "")  # finished: no end to foresee
    assert pace(times[:2], 60, now) == ("", "")  # too few to say
    assert pace([start] * 3, 60, now) == ("", "")  # stored in the same instant: no pace


def test_a_live_runs_pace_counts_only_what_it_stored_since_its_last_start(explored, tmp_path, monkeypatch):
    _, _, _, _, data_dir = explored
    folder = tmp_path / "knife-alan-0"
    folder.mkdir()
    shutil.copy(data_dir / "alan.db", folder / "alan.db")
    with sqlite3.connect(
        folder / "alan.db"
    ) as db:  # the fixture's two explored trajectories, 3 minutes apart
        ids = [
            row[0] for row in db.execute("SELECT id FROM trajectories WHERE phase = 'explore' ORDER BY id")
        ]
        assert len(ids) == 2
        for id_, stamp in zip(ids, ("2026-12-24 10:10:00", "2026-12-24 10:13:00"), strict=True):
            db.execute("UPDATE trajectories SET created_at = ? WHERE id = ?", (stamp, id_))
    monkeypatch.setattr(wave_status, "PACE_MIN", 2)
    live = {folder.resolve(): "pid 1, nice 10"}
    now = datetime(2026, 12, 24, 10, 14, tzinfo=UTC)
    (folder / "log").write_text("2026-12-24T10:00:00Z start x\n")
    assert (folder_row(folder, live, now)["per_hour"], folder_row(folder, live, now)["ends"]) == ("20.0", "")
    (folder / "log").write_text(
        "2026-12-24T10:11:00Z start x\n"
    )  # restarted between them: one since, no pace
    assert folder_row(folder, live, now)["per_hour"] == ""
    (folder / "log").write_text("2026-12-24T10:00:00Z start x\n")
    assert folder_row(folder, {}, now)["per_hour"] == ""  # no live process: no pace
    (folder / "log").write_text("2026-12-24T10:00:00Z start x\n2026-12-24T10:20:00Z exit 130\n")
    assert folder_row(folder, live, now)["per_hour"] == ""  # its last session ended
