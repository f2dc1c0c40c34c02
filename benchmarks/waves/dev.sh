#!/usr/bin/env bash
# One development run of docs/science.md §24 (wave 9): `alan explore --preset paper`, method alan, on kitchen1's
# TARGET, development SEED, objective ARM (current: the defaults; balanced: both terms standardised per plan,
# weighted equally), from the frozen checkout, into a store of its own; resumable (run it again: it resumes the
# store's run from its checkpoint, and does nothing once the run has finished).
#
#   nohup bash benchmarks/waves/dev.sh TARGET SEED ARM &
#
# The store is $LAB/data/dev9/TARGET-SEED-ARM/alan.db. GRID_TREE, LAB and ALAN_NICE as in cell.sh.
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: $0 TARGET SEED current|balanced" >&2
  exit 2
fi
source "$(dirname "$0")/session.sh"
target=$1 seed=$2 arm=$3
case $arm in
  current) weights=() ;;
  balanced) weights=(--set planner.weights.normalize=true --set planner.weights.change_disagreement=1) ;;
  *) echo "unknown arm $arm" >&2; exit 2 ;;
esac
dir=$LAB/data/dev9/$target-$seed-$arm
mkdir -p "$dir"
refuse_if_running "$dir"
if grep -q " exit 0$" "$dir/log" 2>/dev/null; then
  echo "finished already: $dir" >&2
  exit 0
fi
resume=()
# A resumed run keeps the config it was started with (`alan explore` refuses --set with --resume), so the arm's
# weights go to a new run only; its stored config already holds them.
[ -f "$dir/alan.db" ] && resume=(--resume 1) weights=()
cd "$GRID_TREE"
echo "$(date -u +%FT%TZ) start $(git describe --always --dirty) ${resume[*]}" >> "$dir/log"
ALAN_DATA=$dir MUJOCO_GL=egl PYOPENGL_PLATFORM=egl ALAN_TORCH_THREADS=1 \
  "$LAB/.venv/bin/python" -m server.cli explore --preset paper --kitchen kitchen1 --target "$target" --method alan \
  --seed "$seed" --name "dev-$seed-$arm" "${weights[@]}" "${resume[@]}" >> "$dir/log" 2>&1 || rc=$?
echo "$(date -u +%FT%TZ) exit ${rc:-0}" >> "$dir/log"
