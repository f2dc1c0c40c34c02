"""Where a wave's runs stand, read from their folders (the layout of ``benchmarks/waves/cell.sh`` and ``dev.sh``:
FOLDER/alan.db, FOLDER/log): one line per folder with its run's status, the trajectories stored of its total, the
explored ones, its oracle successes and when it stored its last trajectory; whether a process is running it now
(a live process whose ALAN_DATA is the folder) and at which nice; and its log's last start or exit line.

    python -m benchmarks.wave_status data/grid10/*/ data/grid12/*/ data/dev13/*/

Stores are opened read-only; a folder without a store is shown as not started. Nothing is written.
"""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path
from typing import Any

import sqlalchemy as sa

from benchmarks.merge_cells import LOG_EVENT

_EXIT = re.compile(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ exit (\d+)")
COLUMNS = ("folder", "status", "stored", "explored", "successes", "last_stored", "process", "log")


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


def folder_row(folder: Path, live: dict[Path, str]) -> dict[str, Any]:
    """The line of one run folder."""
    row: dict[str, Any] = {"folder": str(folder), "status": "not started", "stored": "", "explored": "",
                           "successes": "", "last_stored": "", "process": live.get(folder.resolve(), ""), "log": ""}
    log = folder / "log"
    if log.is_file():
        text = log.read_text(errors="replace")
        lines = LOG_EVENT.findall(text)
        if lines:
            stamp, kind = lines[-1]
            codes = _EXIT.findall(text) if kind == "exit" else []
            row["log"] = f"{kind} {stamp}" + (f" ({codes[-1]})" if codes else "")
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
    finally:
        engine.dispose()
    schedule = (run.config or {}).get("schedule", {})
    total = schedule.get("random_trajectories", 0) + schedule.get("explore_trajectories", 0)
    return {**row, "status": run.status.value, "stored": f"{stored}/{total}" if total else str(stored),
            "explored": explored, "successes": successes,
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
