"""Goal-reaching results per method x object, in the shape of the paper's Table I."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

METHOD_ORDER = ("lexa", "ec", "awr", "alan", "random")
TARGET_ORDER = ("cabinet", "knife", "fridge", "shelf", "pan", "pot")
TARGET_TITLES = {"cabinet": "Cabinet", "knife": "Knife", "fridge": "Fridge", "shelf": "Top Shelf", "pan": "Pan",
                 "pot": "Pot"}


@dataclass(frozen=True)
class TrialRecord:
    """One goal trial as the table needs it. ``human_success`` (an operator's label) overrides
    ``oracle_success``; a trial with neither is counted as not yet judged."""

    method: str
    target: str
    oracle_success: bool | None
    human_success: bool | None = None

    @property
    def success(self) -> bool | None:
        return self.human_success if self.human_success is not None else self.oracle_success


@dataclass(frozen=True)
class Cell:
    """One method x object entry: the success rate over judged trials (None when none is judged)."""

    successes: int
    judged: int
    trials: int

    @property
    def rate(self) -> float | None:
        return self.successes / self.judged if self.judged else None


def success_table(records: Iterable[TrialRecord]) -> dict[str, dict[str, Cell]]:
    """{method: {target: Cell}} over the given trials."""
    counts: dict[tuple[str, str], list[int]] = {}
    for record in records:
        cell = counts.setdefault((record.method, record.target), [0, 0, 0])
        cell[2] += 1
        if record.success is not None:
            cell[1] += 1
            cell[0] += int(record.success)
    table: dict[str, dict[str, Cell]] = {}
    for (method, target), (successes, judged, trials) in counts.items():
        table.setdefault(method, {})[target] = Cell(successes, judged, trials)
    return table


def _ordered(names: Iterable[str], order: tuple[str, ...]) -> list[str]:
    names = set(names)
    return [name for name in order if name in names] + sorted(names - set(order))


def table_rows(table: dict[str, dict[str, Cell]]) -> tuple[list[str], list[tuple[str, list[Cell | None]]]]:
    """(target columns, [(method, one Cell or None per column)]) in the paper's order."""
    targets = _ordered((target for cells in table.values() for target in cells), TARGET_ORDER)
    methods = _ordered(table, METHOD_ORDER)
    return targets, [(method, [table[method].get(target) for target in targets]) for method in methods]


def format_table(table: dict[str, dict[str, Cell]]) -> str:
    """A Markdown table like Table I: rows methods, columns objects, success rates with two decimals,
    "-" where a method was not run on an object and "?" where no trial is judged yet."""
    targets, rows = table_rows(table)
    lines = ["| | " + " | ".join(TARGET_TITLES.get(t, t) for t in targets) + " |",
             "|---|" + "---|" * len(targets)]
    for method, cells in rows:
        text = ["-" if cell is None else "?" if cell.rate is None else f"{cell.rate:.2f}" for cell in cells]
        lines.append(f"| {method.upper()} | " + " | ".join(text) + " |")
    return "\n".join(lines)
