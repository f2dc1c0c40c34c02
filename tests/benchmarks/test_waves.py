"""benchmarks/waves: a cell or development run still going is left alone, never resumed a second time; the queue
keeps its slots; a finished cell's steps (after_cell.sh) run in order and never overwrite a committed row."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

from core.explore.presets import explore_config, parse_settings

SESSION = Path(__file__).resolve().parents[2] / "benchmarks" / "waves" / "session.sh"


def _would_start(store: Path) -> subprocess.CompletedProcess:
    """session.sh's check for ``store`` in a shell of its own session (its autogroup nice is set, not pytest's)."""
    script = f'source "{SESSION}"; refuse_if_running "$1"; echo would-start'
    return subprocess.run(["setsid", "bash", "-c", script, "bash", str(store)], capture_output=True, text=True,
                          env={**os.environ, "ALAN_CELL_SESSION": "1"}, timeout=60)


def test_a_run_still_going_is_left_alone_and_a_stopped_one_goes_on(tmp_path):
    store, other = tmp_path / "knife-11-current", tmp_path / "knife-11"
    store.mkdir()
    running = subprocess.Popen(["sleep", "120"], env={**os.environ, "ALAN_DATA": str(store)})
    try:
        refused = _would_start(store)
        assert refused.returncode == 0 and "would-start" not in refused.stdout, refused.stderr
        assert f"running already (pid {running.pid}): {store}" in refused.stderr
        assert "would-start" in _would_start(other).stdout, "a prefix of a running store's path is another store"
    finally:
        running.kill()
        running.wait()
    assert "would-start" in _would_start(store).stdout


CELL = SESSION.parent / "cell.sh"


def test_a_cell_runs_with_one_torch_thread_unless_told_and_skips_once_finished(tmp_path):
    lab, tree = tmp_path, tmp_path / "tree"
    python = lab / ".venv" / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text('#!/usr/bin/env bash\necho "$ALAN_TORCH_THREADS" >> "$ALAN_DATA/threads"\n'
                      'printf "%s\\n" "$@" > "$ALAN_DATA/args"\n')
    python.chmod(0o755)
    tree.mkdir()
    env = {**os.environ, "LAB": str(lab), "GRID_TREE": str(tree), "ALAN_CELL_SESSION": "1"}
    store = lab / "data" / "w" / "fridge-ec-0"
    for extra in ({}, {"CELL_TORCH_THREADS": "2"}):
        done = subprocess.run(["setsid", "bash", str(CELL), "w", "fridge", "ec", "0"], capture_output=True,
                              text=True, timeout=60, env={**env, **extra})
        assert done.returncode == 0, done.stderr
    assert (store / "threads").read_text().split() == ["1", "2"]
    args = (store / "args").read_text().split()
    assert args[:4] == ["-m", "server.cli", "reproduce", "--preset"] and "--no-reach" in args
    (store / "exploration.csv").write_text("kitchen,target\n")  # its row written, and its log ends "exit 0"
    done = subprocess.run(["setsid", "bash", str(CELL), "w", "fridge", "ec", "0"], capture_output=True, text=True,
                          timeout=60, env=env)
    assert "finished already" in done.stderr and (store / "threads").read_text().split() == ["1", "2"]


DEV = SESSION.parent / "dev.sh"


def _dev_args(lab: Path, store_exists: bool, target: str = "knife", arm: str = "balanced",
              wave: str | None = None) -> list[str]:
    """The arguments dev.sh gives `python -m server.cli` for one arm (a stand-in python records them)."""
    python = lab / ".venv" / "bin" / "python"
    python.parent.mkdir(parents=True, exist_ok=True)
    python.write_text('#!/usr/bin/env bash\nprintf "%s\\n" "$@" > "$ALAN_DATA/args"\n')
    python.chmod(0o755)
    store = lab / "data" / (wave or "dev9") / f"{target}-11-{arm}"
    if store_exists:
        store.mkdir(parents=True, exist_ok=True)
        (store / "alan.db").write_bytes(b"")
    tree = lab / "tree"
    tree.mkdir(exist_ok=True)
    env = {**os.environ, "LAB": str(lab), "GRID_TREE": str(tree), "ALAN_CELL_SESSION": "1"}
    if wave:
        env["DEV_WAVE"] = wave
    # In a session of its own, as ``_would_start``: session.sh sets its autogroup's nice, not pytest's.
    done = subprocess.run(["setsid", "bash", str(DEV), target, "11", arm], capture_output=True, text=True,
                          timeout=60, env=env)
    assert done.returncode == 0, done.stderr
    assert (store / "log").read_text().rstrip().endswith(" exit 0")
    return (store / "args").read_text().split()


def _autogroup() -> str:
    path = Path("/proc/self/autogroup")
    return path.read_text() if path.exists() else ""


def test_dev_run_passes_its_arm_to_a_new_run_and_resumes_a_stored_one_as_started(tmp_path):
    before = _autogroup()
    new = _dev_args(tmp_path / "new", store_exists=False)
    assert _autogroup() == before, "dev.sh reniced the test run's own autogroup"
    assert "planner.weights.normalize=true" in new and "--resume" not in new
    resumed = _dev_args(tmp_path / "resumed", store_exists=True)
    # `alan explore` refuses --set on a resumed run: the stored config already holds the arm's weights.
    assert resumed[-2:] == ["--resume", "1"] and "--set" not in resumed


def test_dev_run_finds_its_targets_kitchen_and_passes_the_warm_start_arm(tmp_path):
    args = _dev_args(tmp_path / "fridge", store_exists=False, target="fridge", arm="previous", wave="dev11")
    assert args[args.index("--kitchen") + 1] == "kitchen2" and args[args.index("--target") + 1] == "fridge"
    assert args[args.index("--set") + 1] == "planner.initial_mean=previous" and args.count("--set") == 1
    knife = _dev_args(tmp_path / "knife", store_exists=False, target="knife", arm="current")
    assert knife[knife.index("--kitchen") + 1] == "kitchen1" and "--set" not in knife
    resumed = _dev_args(tmp_path / "resumed", store_exists=True, target="fridge", arm="previous", wave="dev11")
    assert resumed[-2:] == ["--resume", "1"] and "--set" not in resumed
    recent = _dev_args(tmp_path / "recent", store_exists=False, target="knife", arm="recent", wave="dev13")
    settings = [recent[i + 1] for i, word in enumerate(recent) if word == "--set"]
    assert settings == ["schedule.recent_fraction=0.25", "schedule.recent_trajectories=10"]
    schedule = explore_config("paper", "kitchen1", "knife", "alan", settings=parse_settings(settings)).schedule
    assert (schedule.recent_windows, schedule.recent_trajectories) == (4, 10)  # a quarter of 16 windows
    for target, arm in (("sink", "current"), ("fridge", "hot")):
        refused = subprocess.run(["setsid", "bash", str(DEV), target, "11", arm], capture_output=True, text=True,
                                 timeout=60, env={**os.environ, "LAB": str(tmp_path), "ALAN_CELL_SESSION": "1"})
        assert refused.returncode == 2 and "unknown" in refused.stderr


QUEUE = SESSION.parent / "queue.sh"


def _intervals(events: Path) -> dict[str, tuple[float, float]]:
    """``name -> (start, end)`` from the lines ``start NAME T`` / ``end NAME T`` the stand-in runs wrote."""
    spans: dict[str, list[float]] = {}
    for line in events.read_text().splitlines():
        kind, name, at = line.split()
        spans.setdefault(name, [0.0, 0.0])[kind == "end"] = float(at)
    return {name: (start, end) for name, (start, end) in spans.items()}


def test_queue_keeps_at_most_its_slots_going_counting_other_runs_but_not_niced_ones(tmp_path):
    lab, events = tmp_path, tmp_path / "events"
    # A stand-in run: the process that carries ALAN_DATA writes its own start and end, so each interval lies
    # inside the time the queue counts it.
    run = tmp_path / "run.sh"
    run.write_text('ALAN_DATA="$LAB/data/w/$1" bash -c \'echo "start $1 $(date +%s.%N)" >> "$LAB/events"; '
                   'sleep "$2"; echo "end $1 $(date +%s.%N)" >> "$LAB/events"\' bash "$1" "$2"\n')
    env = {**os.environ, "LAB": str(lab)}
    # Another run on the machine, not the queue's, for 4 s; and two niced to 19 for the whole test, not counted:
    # one as session.sh nices a run (its autogroup, or the process where the kernel has no autogroups, as on CI),
    # one with only its own nice (its autogroup at 0 where there are autogroups). With two slots, the outside run
    # and one of the queue's fill them; the queue's own go one at a time until the outside run ends. A count that
    # took in either niced run would start nothing for those 4 s.
    outside = subprocess.Popen(["bash", str(run), "outside", "4"], env=env)
    niced = [subprocess.Popen(["setsid", "bash", "-c", f"{how}; exec env ALAN_DATA={lab}/data/w/niced-{i} sleep 60"],
                              env=env)
             for i, how in enumerate(["echo 19 > /proc/self/autogroup 2>/dev/null || renice -n 19 $$ >/dev/null",
                                      "renice -n 19 $$ >/dev/null"])]
    (tmp_path / "queue").write_text(f"# four runs\n{run} a 1.5\n\n{run} b 1.5\nX=1 {run} c 1.5\n{run} d 1.5\n")
    try:
        done = subprocess.run(["bash", str(QUEUE), "2", str(tmp_path / "queue")], capture_output=True, text=True,
                              timeout=120, env={**env, "QUEUE_POLL_S": "0.2", "QUEUE_SETTLE_S": "1"})
    finally:
        for process in niced:
            process.kill()
            process.wait()
        outside.wait()
    assert done.returncode == 0, done.stderr
    assert done.stdout.count(" start: ") == 4 and "queue done" in done.stdout
    spans = _intervals(events)
    assert sorted(spans) == ["a", "b", "c", "d", "outside"]
    assert [name for name, _ in sorted(spans.items(), key=lambda kv: kv[1][0]) if name != "outside"] == list("abcd")
    assert spans["a"][0] < spans["outside"][1], "the niced run took a slot"
    edges = sorted((t, +1 if i == 0 else -1) for span in spans.values() for i, t in enumerate(span))
    going = peak = 0
    for _, step in edges:
        going += step
        peak = max(peak, going)
    assert peak == 2, f"{peak} runs at once with 2 slots; the queue printed:\n{done.stdout}"


def test_queue_starts_nothing_after_its_deadline_and_says_what_it_left(tmp_path):
    lab, events = tmp_path, tmp_path / "events"
    run = tmp_path / "run.sh"
    run.write_text('ALAN_DATA="$LAB/data/w/$1" bash -c \'echo "start $1 $(date +%s.%N)" >> "$LAB/events"; '
                   'sleep "$2"; echo "end $1 $(date +%s.%N)" >> "$LAB/events"\' bash "$1" "$2"\n')
    (tmp_path / "queue").write_text(f"{run} a 3\n# a comment\n{run} b 1\n{run} c 1\n")
    env = {**os.environ, "LAB": str(lab), "QUEUE_POLL_S": "0.2", "QUEUE_SETTLE_S": "0.5",
           "QUEUE_UNTIL": f"@{int(time.time()) + 2}"}
    # One slot: a starts at once, and its slot frees after the deadline, so b and c never start.
    done = subprocess.run(["bash", str(QUEUE), "1", str(tmp_path / "queue")], capture_output=True, text=True,
                          timeout=60, env=env)
    assert done.returncode == 0, done.stderr
    assert sorted(_intervals(events)) == ["a"], "a run started after the deadline"
    assert f"not started: {run} b 1" in done.stdout and f"not started: {run} c 1" in done.stdout, done.stdout
    assert "a comment" not in done.stdout and "queue done" not in done.stdout
    late = subprocess.run(["bash", str(QUEUE), "1", str(tmp_path / "queue")], capture_output=True, text=True,
                          timeout=30, env={**env, "QUEUE_UNTIL": "half past never"})
    assert late.returncode == 2 and "QUEUE_UNTIL" in late.stderr
    assert sorted(_intervals(events)) == ["a"]


def test_queue_refuses_a_bad_slot_count_or_a_missing_file(tmp_path):
    for args in (["0", str(tmp_path)], ["two", str(tmp_path)], ["2", str(tmp_path / "none")]):
        done = subprocess.run(["bash", str(QUEUE), *args], capture_output=True, text=True, timeout=30)
        assert done.returncode == 2 and "usage" in done.stderr


GOAL_CELL = SESSION.parent / "goal_cell.sh"


def _goal_lab(tmp_path: Path) -> tuple[Path, Path, dict[str, str]]:
    """A lab with a stand-in python (scripts on stdin go to the real one, `-m server.cli ...` records its
    arguments) and one finished cell, data/grid10/fridge-lexa-0."""
    import json
    import sqlite3
    import sys

    lab = tmp_path / "lab"
    python = lab / ".venv" / "bin" / "python"
    python.parent.mkdir(parents=True)
    python.write_text(f'#!/usr/bin/env bash\nif [ "$1" = - ]; then exec "{sys.executable}" "$@"; fi\n'
                      'printf "%s\\n" "$@" > "$ALAN_DATA/args"\n')
    python.chmod(0o755)
    cell = lab / "data" / "grid10" / "fridge-lexa-0"
    (cell / "runs" / "1").mkdir(parents=True)
    (cell / "runs" / "1" / "checkpoint.pt").write_bytes(b"weights")
    with sqlite3.connect(cell / "alan.db") as db:
        db.execute("CREATE TABLE runs (id INTEGER PRIMARY KEY, name TEXT)")
        db.execute("INSERT INTO runs VALUES (1, 'reproduce fridge/lexa/seed0')")
    (cell / "exploration.csv").write_text("kitchen,target\n")
    (cell / "out").mkdir()
    (cell / "out" / "manifest.json").write_text(json.dumps(
        {"goals": {}, "identity": {"features": "tcn", "preset": "paper", "trajectories": None},
         "runs": {"fridge/lexa/seed0": {"explored": True, "reached": False, "run_id": 1, "wall_s": 1.0}}}))
    tree = lab / "tree"
    tree.mkdir()
    env = {**os.environ, "LAB": str(lab), "GRID_TREE": str(tree), "ALAN_CELL_SESSION": "1"}
    return lab, cell, env


def test_a_goal_cell_copies_a_finished_cell_and_reaches_with_the_phi_it_is_given(tmp_path):
    import json
    import sqlite3

    lab, cell, env = _goal_lab(tmp_path)
    other = lab / "data" / "goals14" / "fridge-alan-0" / "features"
    other.mkdir(parents=True)
    (other / "kitchen2.pt").write_bytes(b"phi")
    done = subprocess.run(["setsid", "bash", str(GOAL_CELL), str(cell)], capture_output=True, text=True,
                          timeout=60, env=env)
    assert done.returncode == 0, done.stderr
    copy = lab / "data" / "goals14" / "fridge-lexa-0"
    with sqlite3.connect(copy / "alan.db") as db:
        assert db.execute("SELECT name FROM runs").fetchall() == [("reproduce fridge/lexa/seed0",)]
    assert (copy / "runs" / "1" / "checkpoint.pt").read_bytes() == b"weights"
    assert (copy / "features" / "kitchen2.pt").read_bytes() == b"phi", "tcn's cache from another copy"
    args = (copy / "args").read_text().split()
    assert args[:3] == ["-m", "server.cli", "reproduce"] and "--no-reach" not in args
    assert args[args.index("--goal-results") + 1] == str(copy / "goals.csv")
    assert args[args.index("--features") + 1] == "tcn" and args[args.index("--first-seed") + 1] == "0"
    assert (copy / "log").read_text().rstrip().endswith(" exit 0")
    assert json.loads((cell / "out" / "manifest.json").read_text())["identity"]["features"] == "tcn", "source kept"

    # Another phi: a wave of its own, its manifest keyed by that phi, no tcn cache copied.
    env = {**env, "GOAL_FEATURES": "pixels", "GOAL_WAVE": "goals15"}
    done = subprocess.run(["setsid", "bash", str(GOAL_CELL), str(cell)], capture_output=True, text=True,
                          timeout=60, env=env)
    assert done.returncode == 0, done.stderr
    copy = lab / "data" / "goals15" / "fridge-lexa-0"
    manifest = json.loads((copy / "out" / "manifest.json").read_text())
    assert manifest["identity"]["features"] == "pixels" and manifest["runs"]["fridge/lexa/seed0"]["explored"]
    args = (copy / "args").read_text().split()
    assert args[args.index("--features") + 1] == "pixels" and not (copy / "features").exists()


def test_a_goal_cell_refuses_a_cell_that_has_not_finished(tmp_path):
    lab, cell, env = _goal_lab(tmp_path)
    (cell / "exploration.csv").unlink()
    done = subprocess.run(["setsid", "bash", str(GOAL_CELL), str(cell)], capture_output=True, text=True,
                          timeout=60, env=env)
    assert done.returncode == 2 and "has not finished" in done.stderr
    assert not (lab / "data" / "goals14" / "fridge-lexa-0").exists()


AFTER_CELL = SESSION.parent / "after_cell.sh"
RETRIEVAL_HEADER = ("store,run,goal,target,method,seed,features,searched,successes,best_success_rank,success_ranks,"
                    "success_offsets,top1,top2\n")
ALAN_0 = "data/goals16/fridge-alan-0,1,1,fridge,alan,0,change,150,0,,,,7,9\n"
ALAN_1 = "data/goals16/fridge-alan-1,1,1,fridge,alan,1,change,150,1,2,2,0.4,3,8\n"
LEXA_0 = "data/goals16/fridge-lexa-0,1,1,fridge,lexa,0,change,150,3,1,1 2 5,0.0 0.1 0.0,4,6\n"


def _after_lab(tmp_path: Path, new_retrieval: str) -> tuple[Path, Path, dict[str, str]]:
    """A lab for after_cell.sh: one finished cell, data/grid14/fridge-lexa-0, committed results with two retrieval
    rows, and a stand-in python that records each `-m MODULE ...` call in order (scripts on stdin go to the real
    one), writes the goal copy's goals.csv for `server.cli`, and ``new_retrieval`` as goal_retrieval's --out."""
    import sys

    lab, cell, env = _goal_lab(tmp_path)
    (lab / "data" / "grid14").mkdir()
    cell = cell.rename(lab / "data" / "grid14" / cell.name)
    (cell / "log").write_text("2026-12-25T10:00:00Z start abc\n2026-12-25T12:00:00Z exit 0\n")
    results = lab / "docs" / "results"
    results.mkdir(parents=True)
    (results / "exploration.csv").write_text("kitchen,target,method,seed,preset,explored,successes,wall_s\n"
                                             "kitchen2,fridge,lexa,0,paper,125,3,6000\n"
                                             "kitchen2,fridge,lexa,10,paper,125,1,6100\n")
    (results / "goal_retrieval38.csv").write_text(RETRIEVAL_HEADER + ALAN_0 + ALAN_1)
    (lab / "retrieval.new").write_text(new_retrieval)
    python = lab / ".venv" / "bin" / "python"
    python.write_text(f"""#!/usr/bin/env bash
if [ "$1" = - ]; then exec "{sys.executable}" "$@"; fi
echo "$*" >> "$CALLS"
case $2 in
  server.cli) echo "kitchen,target,method,seed,trials,successes" > "$ALAN_DATA/goals.csv" ;;
  benchmarks.goal_retrieval) while [ $# -gt 0 ]; do [ "$1" = --out ] && cp "{lab}/retrieval.new" "$2"; shift; done ;;
esac
""")
    return lab, cell, {**env, "CALLS": str(lab / "calls")}


def _after_cell(cell: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    # A session of its own: goal_cell.sh sets its autogroup's nice, which must not be pytest's.
    return subprocess.run(["setsid", "bash", str(AFTER_CELL), str(cell)], capture_output=True, text=True,
                          timeout=120, env=env)


def _modules(lab: Path) -> list[str]:
    return [line.split()[1] for line in (lab / "calls").read_text().splitlines()]


def test_after_cell_runs_a_finished_cells_steps_in_order_and_adds_retrieval_rows(tmp_path):
    lab, cell, env = _after_lab(tmp_path, RETRIEVAL_HEADER + ALAN_0 + ALAN_1 + LEXA_0)
    done = _after_cell(cell, env)
    assert done.returncode == 0, done.stderr
    assert _modules(lab) == ["benchmarks.merge_cells", "benchmarks.grid_figure", "benchmarks.dense_figures",
                             "benchmarks.seed_power", "server.cli", "benchmarks.merge_cells",
                             "benchmarks.goal_trials", "benchmarks.goal_trials", "benchmarks.goal_retrieval"]
    calls = (lab / "calls").read_text().splitlines()
    assert calls[0] == "-m benchmarks.merge_cells data/grid14/fridge-lexa-0/", "the wave's cells, expanded"
    assert "--features change" in calls[4] and "--features change" in calls[8]
    assert "data/goals16/fridge-lexa-0/" in calls[5] and "--merge docs/results/goal_trials.csv" in calls[6]
    assert "kitchen2,fridge,lexa,0," in done.stdout and "kitchen2,fridge,lexa,10," not in done.stdout
    assert done.stdout.rstrip().endswith("done: 1 new retrieval rows")
    table = lab / "docs" / "results" / "goal_retrieval38.csv"
    assert table.read_text() == RETRIEVAL_HEADER + ALAN_0 + ALAN_1 + LEXA_0
    assert not (lab / "data" / "goal_retrieval38.new.csv").exists()
    assert (lab / "data" / "goals16" / "fridge-lexa-0" / "log").read_text().rstrip().endswith(" exit 0")


def test_after_cell_keeps_the_committed_retrieval_table_when_a_committed_row_changed(tmp_path):
    changed = RETRIEVAL_HEADER + ALAN_0.replace(",7,9", ",7,8") + ALAN_1 + LEXA_0
    lab, cell, env = _after_lab(tmp_path, changed)
    table = lab / "docs" / "results" / "goal_retrieval38.csv"
    before = table.read_text()
    done = _after_cell(cell, env)
    assert done.returncode == 1
    assert "1 committed retrieval rows differ or are gone" in done.stderr
    assert ALAN_0.strip() in done.stderr, "names the row"
    assert table.read_text() == before
    assert (lab / "data" / "goal_retrieval38.new.csv").read_text() == changed


def test_after_cell_refuses_an_unfinished_cell_and_skips_table_i_when_told(tmp_path):
    lab, cell, env = _after_lab(tmp_path, RETRIEVAL_HEADER)
    (cell / "log").write_text("2026-12-25T10:00:00Z start abc\n2026-12-25T12:00:00Z exit 143\n")
    done = _after_cell(cell, env)
    assert done.returncode == 1 and f"not finished (its log does not end with exit 0): {cell}" in done.stderr
    assert not (lab / "calls").exists(), "nothing ran"

    (cell / "log").write_text("2026-12-25T10:00:00Z start abc\n2026-12-25T12:00:00Z exit 0\n")
    done = _after_cell(cell, {**env, "AFTER_GOALS": "0"})
    assert done.returncode == 0, done.stderr
    assert _modules(lab)[-1] == "benchmarks.seed_power" and done.stdout.rstrip().endswith("done (no Table I)")
    assert not (lab / "data" / "goals16").exists()
    usage = subprocess.run(["bash", str(AFTER_CELL)], capture_output=True, text=True, timeout=30)
    assert usage.returncode == 2 and "usage" in usage.stderr


def test_every_committed_queue_line_names_a_script_here_and_a_known_cell():
    """A typo in a queue line costs a session (the queue starts it, the cell fails at once, its slot moves on): each
    line of benchmarks/waves/*.queue names a script in this folder, and a cell.sh line a known target, a method of
    the lab's five and an integer seed; no (wave, target, method, seed) appears twice in one file."""
    from core.explore.methods import METHODS
    from core.kitchen.layout import KITCHENS

    targets = {target for kitchen in KITCHENS.values() for target in kitchen}
    queues = sorted(SESSION.parent.glob("*.queue"))
    assert any(queue.name == "wave16.queue" for queue in queues)
    for queue in queues:
        cells = []
        for number, line in enumerate(queue.read_text().splitlines(), start=1):
            if not line.strip() or line.lstrip().startswith("#"):
                continue
            words = line.split()
            while words and "=" in words[0] and words[0].split("=")[0].isidentifier():
                words = words[1:]
            where = f"{queue.name}:{number}: {line}"
            assert words and (SESSION.parent / words[0]).is_file(), where
            if words[0] == "cell.sh":
                assert len(words) >= 5, where
                wave, target, method, seed = words[1:5]
                assert target in targets and method in METHODS and seed.isdigit(), where
                cells.append((wave, target, method, seed))
            elif words[0] == "dev.sh":
                assert len(words) >= 4 and words[1] in targets and words[2].isdigit(), where
        assert len(cells) == len(set(cells)), f"{queue.name} names a cell twice"
