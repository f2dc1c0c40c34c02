#!/usr/bin/env bash
# Everything a finished grid cell adds to the committed results, in order (docs/reproduction.md, "On a machine that
# does not outlive a session"): the cell's wave merged into docs/results/ (`benchmarks.merge_cells`), Fig. 7's grid
# figure, the dense figures and the seed-paired tests redrawn from those files; then Table I for the cell (a copy at
# phi = change by goal_cell.sh), its trials merged into goals.csv, goal_trials.csv and goal_phases.csv, and the
# retrieval table redrawn over every goals16 copy here, with a check that the rows already committed are unchanged.
# Nothing here runs while the cell runs, and the cell's store is only read (goal_cell.sh works on a copy).
#
#   bash benchmarks/waves/after_cell.sh data/grid14/cabinet-alan-4 > data/after_cabinet-alan-4.log 2>&1
#
# GOAL_WAVE (default goals16) and GRID_TREE (default /work/wt/grid7c: `frozen_tree.sh /work/wt/grid7c b88fc80
# 9e83eec`) as in goal_cell.sh; AFTER_GOALS=0 skips Table I (for an object Table I has no goal for). Exit 1 if the
# cell has not finished or a committed retrieval row changed (the new table is then left in data/, not committed).
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: $0 CELL_FOLDER (data/WAVE/TARGET-METHOD-SEED, finished)" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
LAB=${LAB:-$(cd "$here/../.." && pwd)}
cell=$(cd "$1" && pwd)
name=$(basename "$cell") wave=$(basename "$(dirname "$cell")")
goal_wave=${GOAL_WAVE:-goals16}
if ! tail -n 1 "$cell/log" 2>/dev/null | grep -q " exit 0$"; then
  echo "not finished (its log does not end with exit 0): $cell" >&2
  exit 1
fi
export MUJOCO_GL=egl PYOPENGL_PLATFORM=egl
python=$LAB/.venv/bin/python
cd "$LAB"
stamp() { echo "$(date -u +%FT%TZ) $*"; }

stamp "merge data/$wave"
$python -m benchmarks.merge_cells "data/$wave"/*/ | tail -n 3
$python -m benchmarks.grid_figure
$python -m benchmarks.dense_figures --out docs/results/exploration_dense.csv \
  --cells docs/results/exploration_dense_cells.csv > /dev/null
$python -m benchmarks.seed_power --out docs/results/seed_power.csv > /dev/null
grep -h ",${name//-/,}," docs/results/exploration.csv || true
[ "${AFTER_GOALS:-1}" = 0 ] && { stamp "done (no Table I)"; exit 0; }

stamp "Table I copy of $name"
GRID_TREE=${GRID_TREE:-/work/wt/grid7c} GOAL_FEATURES=change GOAL_WAVE=$goal_wave \
  bash "$here/goal_cell.sh" "$cell" > "data/goal_$name.log" 2>&1
tail -n 1 "data/$goal_wave/$name/log" | grep -q " exit 0$" || { echo "goal copy failed: data/$goal_wave/$name/log" >&2; exit 1; }
cat "data/$goal_wave/$name/goals.csv"
$python -m benchmarks.merge_cells "data/$goal_wave"/*/ | tail -n 1
$python -m benchmarks.goal_trials "data/$goal_wave/$name" --merge docs/results/goal_trials.csv | tail -n 1
$python -m benchmarks.goal_trials --summary docs/results/goal_trials.csv --out docs/results/goal_phases.csv > /dev/null

stamp "retrieval table over data/$goal_wave"
new=data/goal_retrieval38.new.csv old=docs/results/goal_retrieval38.csv
$python -m benchmarks.goal_retrieval --data "data/$goal_wave"/*/ --features change --out "$new" > /dev/null
missing=$(comm -23 <(sort "$old") <(sort "$new"))
if [ -n "$missing" ]; then
  echo "$(wc -l <<< "$missing") committed retrieval rows differ or are gone; the new table is $new, not committed" >&2
  head -n 5 <<< "$missing" >&2
  exit 1
fi
added=$(comm -13 <(sort "$old") <(sort "$new") | wc -l)
mv "$new" "$old"
stamp "done: $added new retrieval rows"
