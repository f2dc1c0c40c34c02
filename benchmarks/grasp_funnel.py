"""How far each explored trajectory got towards its target's success, read from a lab's store: touched the
target, held it in a closed gripper, moved it, raised it (free bodies), succeeded. A lift or a pull needs every
stage in turn; where a method's trajectories fall out of the funnel says what its objective does not reach
(docs/science.md §31: ALAN's knife runs that held the knife for many steps without raising it).

    python -m benchmarks.grasp_funnel --db data/grid*/*/alan.db --out docs/results/grasp_funnel.csv
    python -m benchmarks.grasp_funnel --db data/grid/alan.db --block 25   # the same, per 25 explored trajectories

``touched``: the simulator saw the robot in contact with the target on at least one step (``contact_steps``);
``held``: the gripper was commanded closed while in contact for at least ``--hold`` consecutive steps
(``grasp_hold``), which counts closed fingers pressed onto the part as well as a grasp; ``pinched``: for at least
``--pinch`` consecutive steps the fingers were commanded shut on this step and the one before and still stood
more than ``core.explore.rollout.PINCH_WIDTH`` apart, i.e. something stopped them (a grasp; read from the stored
proprioception, which cannot say of which object: trajectories recorded since §31 also carry ``grasp_pinch``,
the same in contact with the target); ``moved``: the target moved past ``layout.MOVED_TOLERANCE``; ``held_moved``: both;
``raised``: a free body's centre rose at least ``--raise`` metres above where the trajectory found it (empty for
hinged and sliding parts). ``tilted``: explored trajectories that found a free target tipped more than
``TILTED`` from the world's vertical (a knife on its side or upside down after earlier play: objects are not put
back between trajectories), and ``tilted_successes`` the successes among them (both empty for other parts).
``events``: the successes by the oracle's event (``closed:3 opened:4``). Read from the stored instrumentation and
object states: no method ever sees them.
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass

import numpy as np
import sqlalchemy as sa

from benchmarks.what_moved import (
    block_row,
    checked_block,
    explored_blocks,
    read_stores,
    store_arguments,
    store_runs,
    write_rows,
    write_table,
)
from core.explore.rollout import PINCH_WIDTH
from core.kitchen import layout
from core.kitchen.oracle import tilt

COLUMNS = ("kitchen", "target", "method", "seed", "preset", "first", "explored", "touched", "held", "pinched",
           "moved", "held_moved", "pinched_moved", "raised", "successes", "tilted", "tilted_successes", "hold_max",
           "pinch_max", "rise_max", "events", "run", "name")
HOLD = 3
PINCH = 2
RAISE = 0.02
TILTED = np.pi / 4


def longest_pinch(actions: np.ndarray, proprio: np.ndarray, deadband: float = 0.0) -> int:
    """The longest run of steps whose fingers were commanded shut on that step and the one before (the fingers
    had a step to close) and were still more than ``PINCH_WIDTH`` apart after it. ``actions`` (T, 7), ``proprio``
    (T+1, 15) of one trajectory; the gripper starts a trajectory open (``AlanKitchenEnv.reset``)."""
    from core.kitchen.controller import gripper_closed
    from core.kitchen.env import PROPRIO_NAMES

    width = np.asarray(proprio)[1:, PROPRIO_NAMES.index("gripper_width")]
    closed, previous, run, best = False, False, 0, 0
    for command, after in zip(np.asarray(actions)[:, 6], width, strict=True):
        previous, closed = closed, gripper_closed(float(command), closed, deadband)
        run = run + 1 if closed and previous and after > PINCH_WIDTH else 0
        best = max(best, run)
    return best


@dataclass(frozen=True)
class Stages:
    """How far one trajectory got (``stages``)."""

    touched: bool
    held: bool
    pinched: bool
    moved: bool
    raised: bool | None  # None: the target is not a free body
    tilted: bool | None  # the trajectory found the target tipped past TILTED; None likewise
    rise: float  # metres; NaN likewise
    hold: int  # longest hold, steps
    pinch: int  # longest pinch, steps


def stages(kitchen: str, target: str, info: dict, object_states: np.ndarray, actions: np.ndarray,
           proprio: np.ndarray, deadband: float = 0.0, hold: int = HOLD, pinch: int = PINCH,
           raise_by: float = RAISE) -> Stages:
    """One trajectory's stages: touched, held, pinched, moved (bools), raised (bool, None for a part that is not a
    free body), its rise in metres (NaN likewise) and its longest hold and pinch in steps."""
    if "contact_steps" not in info or "grasp_hold" not in info:
        raise ValueError("trajectories without contact instrumentation (contact_steps, grasp_hold)")
    part = layout.object_parts(kitchen, object_states)[target]
    moved = layout.moved(target, max(layout.motion(target, part[0], now) for now in part))
    free = layout.OBJECTS[target].kind == "free"
    rise = float(part[:, 2].max() - part[0, 2]) if free else float("nan")
    tilted = bool(tilt(part[0, 3:7]) > TILTED) if free else None
    pinched = longest_pinch(actions, proprio, deadband)
    return Stages(touched=info["contact_steps"] > 0, held=info["grasp_hold"] >= hold, pinched=pinched >= pinch,
                  moved=moved, raised=(rise >= raise_by) if free else None, tilted=tilted, rise=rise,
                  hold=int(info["grasp_hold"]),
                  pinch=pinched)


def success_events(trajectories) -> str:
    """The oracle's events of the successes among ``trajectories`` (rows with ``success`` and ``event``), counted:
    ``"closed:3 opened:4"``. A door one trajectory left open is often closed by the next one's reset and approach,
    so a hinged part's successes come in pairs (docs/science.md §31)."""
    counts = Counter(row.event or "success" for row in trajectories if row.success)
    return " ".join(f"{event}:{count}" for event, count in sorted(counts.items()))


def funnel_rows(engine: sa.Engine, finished_only: bool = True, block: int | None = None, hold: int = HOLD,
                pinch: int = PINCH, raise_by: float = RAISE) -> list[dict[str, object]]:
    """One row per run (or per ``block`` of its explored trajectories, in order): how many reached each stage."""
    from storage.codecs import decode_array
    from storage.models import Run, Trajectory, TrajectoryArrays

    rows: list[dict[str, object]] = []
    with engine.connect() as connection:
        for run in store_runs(connection, finished_only, Run.config):
            free = layout.OBJECTS[run.target].kind == "free"
            deadband = float(((run.config or {}).get("env") or {}).get("gripper_deadband", 0.0))
            for chunk in explored_blocks(connection, run, block, Trajectory.success, Trajectory.event, Trajectory.info,
                                         TrajectoryArrays.object_state, TrajectoryArrays.actions,
                                         TrajectoryArrays.proprio):
                found = [stages(run.kitchen, run.target, row.info, decode_array(row.object_state),
                                decode_array(row.actions), decode_array(row.proprio), deadband, hold, pinch, raise_by)
                         for row in chunk]
                rows.append(block_row(run, chunk[0].position, len(chunk), {
                    "touched": sum(s.touched for s in found), "held": sum(s.held for s in found),
                    "pinched": sum(s.pinched for s in found), "moved": sum(s.moved for s in found),
                    "held_moved": sum(s.held and s.moved for s in found),
                    "pinched_moved": sum(s.pinched and s.moved for s in found),
                    "raised": sum(bool(s.raised) for s in found) if free else "",
                    "successes": int(sum(bool(row.success) for row in chunk)),
                    "tilted": sum(bool(s.tilted) for s in found) if free else "",
                    "tilted_successes": sum(bool(s.tilted) and bool(row.success) for s, row in zip(found, chunk,
                                                                                                  strict=True))
                    if free else "",
                    "hold_max": max((s.hold for s in found), default=0),
                    "pinch_max": max((s.pinch for s in found), default=0),
                    "rise_max": max((s.rise for s in found), default=float("nan")) if free else float("nan"),
                    "events": success_events(chunk),
                }))
    return rows


def write_csv(rows: list[dict[str, object]], handle) -> None:
    write_table(rows, handle, COLUMNS, 3, nan="")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    store_arguments(parser, "one row per N explored trajectories instead of one per run")
    parser.add_argument("--hold", type=int, default=HOLD, metavar="STEPS",
                        help=f"consecutive closed-in-contact steps that count as held (default {HOLD})")
    parser.add_argument("--pinch", type=int, default=PINCH, metavar="STEPS",
                        help=f"consecutive steps with the fingers stopped on something that count as pinched (default {PINCH})")
    parser.add_argument("--raise", dest="raise_by", type=float, default=RAISE, metavar="M",
                        help=f"a free target's rise that counts as raised, in metres (default {RAISE})")
    args = parser.parse_args(argv)
    block = checked_block(args)
    if args.hold < 1:
        raise SystemExit("--hold must be at least 1 step")
    if args.pinch < 1:
        raise SystemExit("--pinch must be at least 1 step")
    if not args.raise_by > 0:
        raise SystemExit("--raise must be a positive distance in metres")
    rows = read_stores(args.db, lambda engine: funnel_rows(engine, finished_only=not args.all, block=block,
                                                           hold=args.hold, pinch=args.pinch, raise_by=args.raise_by))
    write_rows(rows, args.out, write_csv)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
