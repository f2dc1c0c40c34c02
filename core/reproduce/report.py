"""The reproduction's report: the exploration figure (like Fig. 7), the goal table (like Table I), raw CSVs."""

from __future__ import annotations

import csv
import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from core.goals.results import (
    METHOD_ORDER,
    TARGET_ORDER,
    TARGET_TITLES,
    TrialRecord,
    format_table,
    success_table,
)
from core.reproduce.stats import LEVEL, agreement, bootstrap_band

METHOD_COLOURS = {"alan": "tab:red", "ec": "tab:blue", "awr": "tab:green", "lexa": "tab:orange", "random": "tab:gray"}
"""ALAN in red, as in the paper's figure."""


@dataclass(frozen=True)
class ExplorationRecord:
    """One stored trajectory of an exploration run, as the figure needs it (``success``: the oracle's;
    ``human_success``: the operators' verdict, the majority of its current labels, None when unlabelled)."""

    target: str
    method: str
    seed: int
    run_id: int
    index: int
    phase: str
    success: bool
    human_success: bool | None = None


@dataclass(frozen=True)
class GoalTrialRecord:
    """One goal-reaching trial of a run (``human_success``, when labelled, overrides the oracle)."""

    target: str
    method: str
    seed: int
    run_id: int
    goal_id: int
    trial: int
    oracle_success: bool | None
    human_success: bool | None
    distance: float | None


@dataclass(frozen=True)
class Curve:
    """Cumulative coincidental successes after each explored trajectory: the mean over seeds and its
    percentile-bootstrap 90 % band from resampling the seeds (``core.reproduce.stats``; the curves are
    cut to the shortest seed's length)."""

    target: str
    method: str
    seeds: int
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray


def _ordered(names: set[str], order: Sequence[str]) -> list[str]:
    return [name for name in order if name in names] + sorted(names - set(order))


Source = Literal["oracle", "human", "oracle_on_labelled"]


def exploration_curves(records: Sequence[ExplorationRecord], source: Source = "oracle") -> list[Curve]:
    """One curve per (target, method) over the explored phase (the random phase is every method's
    shared start and is left out, as in the paper's plots of the exploration phase).

    ``source="human"`` counts the operators' verdicts over the labelled explored trajectories only, in
    index order: an unlabelled trajectory is skipped (neither success nor failure), so step n of a
    curve is "after the n-th labelled trajectory"; runs with no label are left out and seeds are cut
    to the fewest labelled. ``"oracle_on_labelled"`` is the oracle's count over those same trajectories.
    """
    per_run: dict[tuple[str, str, int], list[ExplorationRecord]] = {}
    for record in records:
        if record.phase == "explore" and (source == "oracle" or record.human_success is not None):
            per_run.setdefault((record.target, record.method, record.seed), []).append(record)
    curves = []
    for target in _ordered({key[0] for key in per_run}, TARGET_ORDER):
        for method in _ordered({key[1] for key in per_run if key[0] == target}, METHOD_ORDER):
            runs = [sorted(rows, key=lambda row: row.index) for key, rows in sorted(per_run.items())
                    if key[0] == target and key[1] == method]
            length = min(len(rows) for rows in runs)
            cumulative = np.stack([np.cumsum([_verdict(row, source) for row in rows[:length]])
                                   for rows in runs]).astype(float)
            assert cumulative.shape == (len(runs), length), cumulative.shape
            mean, low, high = bootstrap_band(cumulative)
            curves.append(Curve(target, method, len(runs), mean, low, high))
    return curves


def _verdict(record: ExplorationRecord, source: Source) -> bool:
    if source == "human":
        assert record.human_success is not None, record
        return record.human_success
    return record.success


def plot_exploration(curves: Sequence[Curve], path: Path, title: str = "", reference: Sequence[Curve] = (),
                     xlabel: str = "explored trajectories", ylabel: str = "cumulative coincidental successes",
                     note: str = "") -> None:
    """One panel per object (three to a row, like Fig. 7): mean cumulative successes against explored
    trajectories, with the bootstrap 90 % band of that mean over seeds. ``reference`` curves (same
    targets and methods) are drawn dashed, without bands; ``note`` is a line under the title."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    targets = list(dict.fromkeys(curve.target for curve in curves))
    assert targets, "nothing to plot: no explored trajectories"
    columns = min(3, len(targets))
    rows = -(-len(targets) // columns)
    figure, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.4 * rows), squeeze=False)
    for axis, target in zip(axes.flat, targets, strict=False):
        panel = [curve for curve in curves if curve.target == target]
        for curve in panel:
            steps = np.arange(1, len(curve.mean) + 1)
            colour = METHOD_COLOURS.get(curve.method)
            seeds = f"{curve.seeds} seed{'s' if curve.seeds > 1 else ''}"
            axis.plot(steps, curve.mean, color=colour, drawstyle="steps-post",
                      label=f"{curve.method.upper()} (mean of {seeds})")
            if curve.seeds > 1:
                axis.fill_between(steps, curve.low, curve.high, color=colour, alpha=0.2, linewidth=0, step="post")
        others = [curve for curve in reference if curve.target == target]
        for curve in others:
            axis.plot(np.arange(1, len(curve.mean) + 1), curve.mean, color=METHOD_COLOURS.get(curve.method),
                      drawstyle="steps-post", linestyle="--", linewidth=0.9, alpha=0.8)
        if any(curve.seeds > 1 for curve in panel):
            axis.text(0.98, 0.02, f"bands: bootstrap {LEVEL:.0%} over seeds", transform=axis.transAxes,
                      ha="right", va="bottom", fontsize="x-small", color="0.35")
        # Counts: integer ticks from zero (a line at zero stays visible), room above the best seed.
        top = 1.15 * max(1.0, max(float(curve.high.max()) for curve in [*panel, *others]))
        axis.set_ylim(-0.03 * top, top)
        axis.xaxis.set_major_locator(MaxNLocator(integer=True))
        axis.yaxis.set_major_locator(MaxNLocator(integer=True))
        axis.set_title(TARGET_TITLES.get(target, target))
        axis.set_xlabel(xlabel)
        axis.set_ylabel(ylabel)
        axis.grid(alpha=0.3)
        axis.legend(fontsize="small", loc="upper left")
    for axis in list(axes.flat)[len(targets):]:
        axis.set_visible(False)
    if title or note:
        figure.suptitle("\n".join(part for part in (title, note) if part))
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=120)
    plt.close(figure)


RESULT_COLUMNS = ("kitchen", "target", "method", "seed", "preset", "explored", "successes", "wall_s")
"""``docs/results/exploration.csv``: one row per finished exploration run (DESIGN.md's contract)."""


@dataclass(frozen=True)
class RunResult:
    """One finished exploration run: oracle successes among its ``explored`` (non-random) trajectories."""

    kitchen: str
    target: str
    method: str
    seed: int
    preset: str
    explored: int
    successes: int
    wall_s: float


GOAL_COLUMNS = ("kitchen", "target", "method", "seed", "preset", "trials", "successes")
"""``docs/results/goals.csv``: one row per (run, object's goal) reached. DESIGN.md names the columns
without ``preset``; it is added, as in exploration.csv, so that runs of two presets cannot overwrite
each other's rows."""


@dataclass(frozen=True)
class GoalResult:
    """One run's goal-reaching trials on its object's goal: ``successes`` counts the operator's verdict
    where one was given, else the oracle's."""

    kitchen: str
    target: str
    method: str
    seed: int
    preset: str
    trials: int
    successes: int


def merge_results(path: Path, results: Sequence[RunResult]) -> None:
    """Write ``results`` into the CSV at ``path``, replacing rows of the same (kitchen, target, method,
    seed, preset) and keeping every other row, so reproductions add to one results file."""
    rows = [{name: str(value) for name, value in dataclasses.asdict(result).items()} | {"wall_s": f"{result.wall_s:.0f}"}
            for result in results]
    merge_rows(Path(path), RESULT_COLUMNS, rows)


def merge_goal_results(path: Path, results: Sequence[GoalResult]) -> None:
    """``merge_results`` for ``docs/results/goals.csv`` (``GOAL_COLUMNS``)."""
    merge_rows(Path(path), GOAL_COLUMNS, [{name: str(value) for name, value in dataclasses.asdict(result).items()}
                                            for result in results])


ROW_KEY = ("kitchen", "target", "method", "seed", "preset")
"""What identifies a row of the results files: one run."""


def merge_rows(path: Path, columns: Sequence[str], new_rows: Sequence[dict[str, str]],
               key: Sequence[str] = ROW_KEY) -> None:
    """Rows keyed by ``key`` (kitchen, target, method, seed, preset, and any more integer columns): the new
    replace the old, the rest are kept; written in (preset, object, method, seed, the rest of the key) order
    through a temporary file, so a crash mid-write leaves the old file whole."""
    rows: dict[tuple[str, ...], dict[str, str]] = {}
    if path.exists():
        with open(path, newline="") as handle:
            for row in csv.DictReader(handle):
                assert tuple(row) == tuple(columns), (path, tuple(row))
                rows[tuple(row[name] for name in key)] = row
    for row in new_rows:
        rows[tuple(row[name] for name in key)] = row
    path.parent.mkdir(parents=True, exist_ok=True)
    rest = [name for name in key if name not in ROW_KEY]
    ordered = sorted(rows.values(), key=lambda row: (row["preset"], _rank(row["target"], TARGET_ORDER),
                                                     _rank(row["method"], METHOD_ORDER), int(row["seed"]),
                                                     *(int(row[name]) for name in rest)))
    partial = path.with_name(path.name + ".partial")
    _write_csv(partial, columns, [[row[name] for name in columns] for row in ordered])
    partial.replace(path)


def _write_curves(path: Path, curves: Sequence[Curve]) -> None:
    _write_csv(path, ["target", "method", "seeds", "explored", "mean", "low", "high"], [
        [curve.target, curve.method, curve.seeds, step + 1, float(curve.mean[step]), float(curve.low[step]),
         float(curve.high[step])] for curve in curves for step in range(len(curve.mean))])


def _rank(name: str, order: Sequence[str]) -> int:
    return order.index(name) if name in order else len(order)


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)


AGREEMENT_COLUMNS = ("target", "kind", "labelled", "agree", "agreement", "kappa", "human_success", "oracle_success")
"""``agreement.csv``: per object (and "all"), the operators' verdicts against the oracle's on the labelled
stored trajectories of the reproduction's runs (kind "exploration", random and explored phases alike)
and on its labelled goal trials (kind "goal")."""

HUMAN_NOTE = "operators' labels; unlabelled trajectories are skipped; dashed: the oracle on the same trajectories"


def agreement_rows(exploration: Sequence[ExplorationRecord], trials: Sequence[GoalTrialRecord]) -> list[list[object]]:
    """``AGREEMENT_COLUMNS`` rows: each object in the paper's order, then "all", for each kind that has labels."""
    pairs: dict[str, list[tuple[str, bool, bool]]] = {
        "exploration": [(r.target, r.human_success, r.success) for r in exploration if r.human_success is not None],
        "goal": [(t.target, t.human_success, t.oracle_success) for t in trials
                 if t.human_success is not None and t.oracle_success is not None]}
    rows: list[list[object]] = []
    for kind, labelled in pairs.items():
        if not labelled:
            continue
        targets = _ordered({target for target, _, _ in labelled}, TARGET_ORDER)
        for target in [*targets, "all"]:
            stats = agreement([(human, oracle) for name, human, oracle in labelled if target in ("all", name)])
            rows.append([target, kind, stats.count, stats.agree, _number(stats.rate), _number(stats.kappa),
                         stats.human_success, stats.oracle_success])
    return rows


def _number(value: float | None) -> str:
    return "" if value is None else f"{value:.3f}"


def format_agreement(rows: Sequence[Sequence[object]]) -> str:
    """agreement.md: a Markdown table of ``agreement_rows`` and a line per kind, or why there is none."""
    if not rows:
        return "Oracle-human agreement: no trajectory of these runs has an operator's label yet.\n"
    lines = ["| object | kind | labelled | agree | agreement | Cohen's kappa |", "|---|---|---|---|---|---|"]
    lines += [f"| {TARGET_TITLES.get(str(row[0]), row[0])} | {row[1]} | {row[2]} | {row[3]} | {row[4]} | "
              f"{row[5] or 'undefined'} |" for row in rows]
    lines.append("")
    for row in rows:
        if row[0] == "all":
            lines.append(f"Oracle-human agreement ({row[1]}): {row[3]} of {row[2]} labelled agree ({row[4]}), "
                         f"Cohen's kappa {row[5] or 'undefined (one class only)'}.")
    return "\n".join(lines) + "\n"


def write_report(out_dir: Path, exploration: Sequence[ExplorationRecord], trials: Sequence[GoalTrialRecord],
                 title: str = "") -> dict[str, Path]:
    """Write everything into ``out_dir`` and return the paths by name:

    exploration.png (the figure), exploration_trajectories.csv (every stored trajectory: its oracle
    verdict, its human verdict where labelled, and the cumulative count over the explored phase),
    exploration_curves.csv (the plotted mean and band), goal_table.md / goal_table.csv (success rate per
    method x object over all seeds' trials), goal_trials.csv (every trial), agreement.csv / agreement.md
    (oracle-human agreement per object, ``agreement_rows``); where operators labelled explored
    trajectories also exploration_human.png (the same figure from their verdicts over the labelled
    trajectories only, the oracle's count on those dashed) and exploration_human_curves.csv.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {name: out_dir / file for name, file in (
        ("figure", "exploration.png"), ("trajectories", "exploration_trajectories.csv"),
        ("curves", "exploration_curves.csv"), ("table_md", "goal_table.md"), ("table_csv", "goal_table.csv"),
        ("trials", "goal_trials.csv"), ("agreement_csv", "agreement.csv"), ("agreement_md", "agreement.md"))}

    rows: list[list[object]] = []
    counts: dict[tuple[str, str, int], tuple[int, int]] = {}
    for record in sorted(exploration, key=lambda r: (r.target, r.method, r.seed, r.index)):
        key = (record.target, record.method, record.seed)
        explored, successes = counts.get(key, (0, 0))
        if record.phase == "explore":
            explored, successes = explored + 1, successes + int(record.success)
            counts[key] = (explored, successes)
        human = "" if record.human_success is None else int(record.human_success)
        rows.append([*dataclasses.astuple(record)[:6], int(record.success), human, explored, successes])
    _write_csv(paths["trajectories"], ["target", "method", "seed", "run_id", "index", "phase", "success",
                                       "human_success", "explored", "cumulative_successes"], rows)

    curves = exploration_curves(exploration)
    _write_curves(paths["curves"], curves)
    plot_exploration(curves, paths["figure"], title)
    human_curves = exploration_curves(exploration, "human")
    if human_curves:
        paths["human_figure"] = out_dir / "exploration_human.png"
        paths["human_curves"] = out_dir / "exploration_human_curves.csv"
        _write_curves(paths["human_curves"], human_curves)
        plot_exploration(human_curves, paths["human_figure"], f"{title} (human labels)" if title else "human labels",
                         reference=exploration_curves(exploration, "oracle_on_labelled"),
                         xlabel="labelled explored trajectories (labelled so far)",
                         ylabel="cumulative human-labelled successes", note=HUMAN_NOTE)
    agreements = agreement_rows(exploration, trials)
    _write_csv(paths["agreement_csv"], AGREEMENT_COLUMNS, agreements)
    paths["agreement_md"].write_text(format_agreement(agreements))

    _write_csv(paths["trials"], [item.name for item in dataclasses.fields(GoalTrialRecord)],
               [dataclasses.astuple(trial) for trial in trials])
    table = success_table(TrialRecord(t.method, t.target, t.oracle_success, t.human_success) for t in trials)
    paths["table_md"].write_text(format_table(table) + "\n" if table else "no goal trials yet\n")
    _write_csv(paths["table_csv"], ["method", "target", "successes", "judged", "trials", "rate"], [
        [method, target, cell.successes, cell.judged, cell.trials, "" if cell.rate is None else cell.rate]
        for method in _ordered(set(table), METHOD_ORDER)
        for target, cell in sorted(table[method].items(), key=lambda item: TARGET_ORDER.index(item[0])
                                   if item[0] in TARGET_ORDER else len(TARGET_ORDER))])
    return paths
