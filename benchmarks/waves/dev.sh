#!/usr/bin/env bash
# One development run (docs/science.md §24, wave 9; §31, wave 11; §33, wave 13): `alan explore --preset paper`, method alan, on
# TARGET (its kitchen), development SEED, arm ARM, from the frozen checkout, into a store of its own; resumable
# (run it again: it resumes the store's run from its checkpoint, and does nothing once the run has finished).
# Arms: current (the defaults); balanced (§24: both objective terms standardised per plan, weighted equally);
# previous (§31: CEM warm-started from the previous plan, planner.initial_mean=previous; needs a tree with the
# option, GRID_TREE=/work/wt/grid7p from `bash benchmarks/waves/frozen_tree.sh /work/wt/grid7p 163debd`);
# recent (§33: a quarter of each training batch from the run's 10 newest trajectories,
# schedule.recent_fraction=0.25; needs GRID_TREE=/work/wt/grid7r from `frozen_tree.sh /work/wt/grid7r 163debd 591d895`).
#
#   nohup bash benchmarks/waves/dev.sh TARGET SEED ARM &
#   DEV_WAVE=dev11 GRID_TREE=/work/wt/grid7p nohup bash benchmarks/waves/dev.sh fridge 10 previous &
#
# The store is $LAB/data/$DEV_WAVE/TARGET-SEED-ARM/alan.db (DEV_WAVE default dev9). GRID_TREE, LAB and ALAN_NICE
# as in cell.sh.
set -euo pipefail
if [ $# -ne 3 ]; then
  echo "usage: $0 TARGET SEED current|balanced|previous|recent" >&2
  exit 2
fi
source "$(dirname "$0")/session.sh"
target=$1 seed=$2 arm=$3
case $target in
  cabinet|knife|pan) kitchen=kitchen1 ;;
  shelf|pot|fridge) kitchen=kitchen2 ;;
  *) echo "unknown target $target" >&2; exit 2 ;;
esac
case $arm in
  current) settings=() ;;
  balanced) settings=(--set planner.weights.normalize=true --set planner.weights.change_disagreement=1) ;;
  previous) settings=(--set planner.initial_mean=previous) ;;
  recent) settings=(--set schedule.recent_fraction=0.25 --set schedule.recent_trajectories=10) ;;
  *) echo "unknown arm $arm" >&2; exit 2 ;;
esac
dir=$LAB/data/${DEV_WAVE:-dev9}/$target-$seed-$arm
mkdir -p "$dir"
refuse_if_running "$dir"
if grep -q " exit 0$" "$dir/log" 2>/dev/null; then
  echo "finished already: $dir" >&2
  exit 0
fi
resume=()
# A resumed run keeps the config it was started with (`alan explore` refuses --set with --resume), so the arm's
# settings go to a new run only; its stored config already holds them.
[ -f "$dir/alan.db" ] && resume=(--resume 1) settings=()
cd "$GRID_TREE"
echo "$(date -u +%FT%TZ) start $(git describe --always --dirty) ${resume[*]}" >> "$dir/log"
ALAN_DATA=$dir MUJOCO_GL=egl PYOPENGL_PLATFORM=egl ALAN_TORCH_THREADS=1 \
  "$LAB/.venv/bin/python" -m server.cli explore --preset paper --kitchen "$kitchen" --target "$target" --method alan \
  --seed "$seed" --name "dev-$seed-$arm" "${settings[@]}" "${resume[@]}" >> "$dir/log" 2>&1 || rc=$?
echo "$(date -u +%FT%TZ) exit ${rc:-0}" >> "$dir/log"
