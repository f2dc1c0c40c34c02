"""Where a wave's runs stand, read from their folders (the layout of ``benchmarks/waves/cell.sh`` and ``dev.sh``:
FOLDER/alan.db, FOLDER/log): one line per folder with its run's status, the trajectories stored of its total, the
explored ones, its oracle successes and when it stored its last trajectory; while a process runs it, its pace (explored
trajectories an hour, over those stored since the log's last start) and when the run will end at that pace; whether a
process is running it now (a live process whose ALAN_DATA is the folder) and at which nice; and its log's last start
or exit line.

    python -m benchmarks.wave_status data/grid10/*/ data/grid12/*/ data/dev13/*/

Stores are opened read-only; a folder without a store is shown as not started. Nothing is written.
"""

from __future__ import annotations

import argparse
import os
import re
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import sqlalchemy as sa

from benchmarks.merge_cells import LOG_EVENT

_EXIT = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ exit (\d+)")
COLUMNS = ("folder", "status", "stored", "explored", "successes", "last_stored", "per_hour", "ends", "process", "log")
PACE_MIN = 3  # explored trajectories stored since the last start before a pace is shown


def live_runs(proc: Path = Path("/proc")) -> dict[Path, str]:
    """Folder -> "pid P, nice N" for each live process with ALAN_DATA set (the process's niceness: the larger of
    its autogroup's, where the kernel has autogroups, and its own)."""
    found: dict[Path, str] = {}
    for entry in proc.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        data = next((item[len(b"ALAN_DATA="):] for item in environ if item.startswith(b"ALAN_DATA=")), None)
        if data is None:
            continue
        nice = int(stat.rsplit(") ", 1)[1].split()[16])
        try:
            nice = max(nice, int((entry / "autogroup").read_text().split()[-1]))
        except (OSError, ValueError, IndexError):
            pass
        folder = Path(os.fsdecode(data)).resolve()
        found.setdefault(folder, f"pid {entry.name}, nice {nice}")
    return found


def pace(times: list[datetime], remaining: int, now: datetime) -> tuple[str, str]:
    """(explored trajectories an hour, when the run ends, UTC) from the store times of the explored trajectories
    stored since the run last started, first to last: the pace between the first and the last, so that the
    restart's loading is left out; blank with fewer than PACE_MIN of them."""
    if len(times) < PACE_MIN or times[-1] <= times[0]:
        return "", ""
    per_hour = (len(times) - 1) / ((times[-1] - times[0]).total_seconds() / 3600)
    ends = max(now, times[-1]) + timedelta(hours=remaining / per_hour)
    return f"{per_hour:.1f}", ends.strftime("%Y-%m-%d %H:%M") if remaining else ""


def folder_row(folder: Path, live: dict[Path, str], now: datetime | None = None) -> dict[str, Any]:
    """The line of one run folder (``now``: an aware time, the current one by default)."""
    now = now or datetime.now(UTC)
    row: dict[str, Any] = {"folder": str(folder), "status": "not started", "stored": "", "explored": "",
                           "successes": "", "last_stored": "", "per_hour": "", "ends": "",
                           "process": live.get(folder.resolve(), ""), "log": ""}
    started: datetime | None = None
    log = folder / "log"
    if log.is_file():
        text = log.read_text(errors="replace")
        lines = LOG_EVENT.findall(text)
        if lines:
            stamp, kind = lines[-1]
            codes = _EXIT.findall(text) if kind == "exit" else []
            row["log"] = f"{kind} {stamp}" + (f" ({codes[-1]})" if codes else "")
            if kind == "start":
                started = datetime.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ").replace(tzinfo=UTC)
    store = folder / "alan.db"
    if not store.is_file():
        return row
    from storage.models import Run, Trajectory

    engine = sa.create_engine(f"sqlite:///file:{store}?mode=ro&uri=true")
    try:
        with engine.connect() as connection:
            runs = connection.execute(sa.select(Run.id, Run.status, Run.config).order_by(Run.id)).all()
            if not runs:
                return {**row, "status": "no run"}
            run = runs[-1]
            stored, explored, successes, last = connection.execute(
                sa.select(sa.func.count(), sa.func.count().filter(Trajectory.phase == "explore"),
                          sa.func.count().filter(Trajectory.success), sa.func.max(Trajectory.created_at))
                .where(Trajectory.run_id == run.id)).one()
            # The pace only while a process runs it, from what it stored since its log's last start.
            times = [] if started is None or not row["process"] else list(connection.execute(
                sa.select(Trajectory.created_at)
                .where(Trajectory.run_id == run.id, Trajectory.phase == "explore", Trajectory.created_at >= started)
                .order_by(Trajectory.created_at)).scalars())
    finally:
        engine.dispose()
    schedule = (run.config or {}).get("schedule", {})
    total = schedule.get("random_trajectories", 0) + schedule.get("explore_trajectories", 0)
    per_hour, ends = pace(times, max(total - stored, 0), now) if total else ("", "")
    return {**row, "status": run.status.value, "stored": f"{stored}/{total}" if total else str(stored),
            "explored": explored, "successes": successes, "per_hour": per_hour, "ends": ends,
            "last_stored": last.strftime("%Y-%m-%d %H:%M") if last is not None else ""}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folders", type=Path, nargs="+", help="run folders (each with alan.db and log, or not yet)")
    args = parser.parse_args(argv)
    missing = [str(folder) for folder in args.folders if not folder.is_dir()]
    if missing:
        raise SystemExit(f"not a folder: {', '.join(missing)}")
    live = live_runs()
    rows = [folder_row(folder, live) for folder in args.folders]
    widths = {name: max(len(name), *(len(str(row[name])) for row in rows)) for name in COLUMNS}
    for values in [dict(zip(COLUMNS, COLUMNS, strict=True)), *rows]:
        print("  ".join(str(values[name]).ljust(widths[name]) for name in COLUMNS).rstrip())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
