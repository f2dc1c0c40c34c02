#!/usr/bin/env bash
# One cell of an evaluation wave (docs/science.md §27): `alan reproduce` for one (object, method, seed) at the
# paper preset, from a frozen checkout, into a store of its own; resumable (run it again: the manifest resumes
# the cell from its checkpoint, or skips it once finished). SIGTERM (benchmarks/waves/stop.sh) stops it at its
# next safe point with a checkpoint.
#
#   nohup bash benchmarks/waves/cell.sh WAVE TARGET METHOD SEED [more alan reproduce arguments] &
#
# The store is $LAB/data/WAVE/TARGET-METHOD-SEED/alan.db, the row its exploration.csv, the log its log.
# GRID_TREE: the frozen checkout the cell runs (default /work/wt/grid7s; §26 says how to rebuild it);
# LAB: the checkout holding data/ and .venv (default the one this script is in); ALAN_NICE: the autogroup nice
# value (default 10; 19 for runs that should take only what the others leave); CELL_TORCH_THREADS: torch's threads
# (default 1: a synchronous cell uses one core with one thread, so N cells fill N cores; 2 lets a lone cell use both,
# scheduling only).
set -euo pipefail
if [ $# -lt 4 ]; then
  echo "usage: $0 WAVE TARGET METHOD SEED [alan reproduce arguments]" >&2
  exit 2
fi
source "$(dirname "$0")/session.sh"
wave=$1 target=$2 method=$3 seed=$4
shift 4
dir=$LAB/data/$wave/$target-$method-$seed
mkdir -p "$dir"
refuse_if_running "$dir"
if [ -s "$dir/exploration.csv" ] && grep -q " exit 0$" "$dir/log" 2>/dev/null; then
  echo "finished already: $dir" >&2  # its row is written; reproduce would only reload it (and log the time)
  exit 0
fi
cd "$GRID_TREE"
echo "$(date -u +%FT%TZ) start $(git describe --always --dirty) $*" >> "$dir/log"
ALAN_DATA=$dir MUJOCO_GL=egl PYOPENGL_PLATFORM=egl ALAN_TORCH_THREADS=${CELL_TORCH_THREADS:-1} \
  "$LAB/.venv/bin/python" -m server.cli reproduce --preset paper --out "$dir/out" --targets "$target" \
  --methods "$method" --first-seed "$seed" --seeds 1 --no-reach --results "$dir/exploration.csv" "$@" \
  >> "$dir/log" 2>&1 || rc=$?
echo "$(date -u +%FT%TZ) exit ${rc:-0}" >> "$dir/log"
