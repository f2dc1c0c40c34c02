#!/usr/bin/env bash
# Table I for a finished wave cell (docs/science.md §34): a copy of the cell's store, run folder and manifest in a
# folder of its own, then `alan reproduce` again on the copy without --no-reach, so that its exploration is skipped
# (the manifest says it finished) and only the goal stage runs: the object's goal captured by the scripted expert,
# reached zero-shot with the run's own data and world model (kNN over phi, CEM refinement, the top 2 retrievals 5
# times each: 10 trials, judged by the oracle), the trials' row written into the copy's goals.csv. The source cell
# is only read, so the committed exploration results cannot change. Resumable: run it again and reproduce skips a
# reached run or reaches it again from scratch (its earlier trials replaced).
#
#   nohup bash benchmarks/waves/goal_cell.sh data/grid10/fridge-alan-0 &
#
# GOAL_FEATURES (default tcn, the cells' own): another goal feature space phi (pixels, world_model: docs/science.md
# §35; change: §36, which needs GRID_TREE=/work/wt/grid7c, `frozen_tree.sh /work/wt/grid7c b88fc80 9e83eec`). A reproduction's manifest is keyed by its preset, trajectory count and phi, and phi concerns reaching only,
# so the copy's manifest takes the new phi before its reproduce runs with --features; its exploration stays finished.
#
# The copy is $LAB/data/$GOAL_WAVE/TARGET-METHOD-SEED (GOAL_WAVE default goals14). phi (the `tcn` goal features,
# trained once per kitchen on random play that no run made) is cached per store: a copy without one takes the cache
# of another copy of the same wave, which the lab loads only if its provenance (data, settings) is the one it would
# train, and retrains otherwise. GRID_TREE: the source cell's checkout with the goal-capture fix of `b88fc80`
# (default /work/wt/grid7g, from `bash benchmarks/waves/frozen_tree.sh /work/wt/grid7g b88fc80`: grid7s's code
# but for core/goals/capture.py, which exploration never runs); LAB and ALAN_NICE as in cell.sh.
set -euo pipefail
if [ $# -ne 1 ]; then
  echo "usage: $0 CELL_FOLDER (data/WAVE/TARGET-METHOD-SEED, finished)" >&2
  exit 2
fi
GRID_TREE=${GRID_TREE:-/work/wt/grid7g}
source "$(dirname "$0")/session.sh"
src=$(cd "$1" && pwd)
name=$(basename "$src")
IFS=- read -r target method seed <<< "$name"
case $target in
  cabinet|knife|pan) kitchen=kitchen1 ;;
  shelf|pot|fridge) kitchen=kitchen2 ;;
  *) echo "not a cell folder (TARGET-METHOD-SEED): $src" >&2; exit 2 ;;
esac
if [ ! -f "$src/exploration.csv" ] || [ ! -f "$src/out/manifest.json" ]; then
  echo "the cell has not finished (no exploration.csv or manifest): $src" >&2
  exit 2
fi
dir=$LAB/data/${GOAL_WAVE:-goals14}/$name
refuse_if_running "$src"
mkdir -p "$dir"
refuse_if_running "$dir"
if [ ! -f "$dir/alan.db" ]; then
  # SQLite's online backup (a consistent copy, the source opened read-only), renamed into place when complete.
  "$LAB/.venv/bin/python" - "$src/alan.db" "$dir/alan.db.part" <<'EOF'
import sqlite3, sys
source = sqlite3.connect(f"file:{sys.argv[1]}?mode=ro", uri=True)
target = sqlite3.connect(sys.argv[2])
source.backup(target)
target.close()
source.close()
EOF
  rm -rf "$dir/runs" "$dir/out"
  cp -r "$src/runs" "$dir/runs"
  mkdir -p "$dir/out"
  "$LAB/.venv/bin/python" - "$src/out/manifest.json" "$dir/out/manifest.json" "${GOAL_FEATURES:-tcn}" <<'EOF'
import json, sys
manifest = json.load(open(sys.argv[1]))
assert manifest["identity"]["features"] == "tcn", manifest["identity"]
manifest["identity"]["features"] = sys.argv[3]
json.dump(manifest, open(sys.argv[2], "w"), indent=2, sort_keys=True)
EOF
  mv "$dir/alan.db.part" "$dir/alan.db"
fi
if [ "${GOAL_FEATURES:-tcn}" = tcn ] && [ ! -f "$dir/features/$kitchen.pt" ]; then
  for cache in "$LAB"/data/"${GOAL_WAVE:-goals14}"/*/features/"$kitchen".pt; do
    if [ -f "$cache" ]; then
      mkdir -p "$dir/features"
      cp "$cache" "$dir/features/$kitchen.pt.part"
      mv "$dir/features/$kitchen.pt.part" "$dir/features/$kitchen.pt"
      break
    fi
  done
fi
cd "$GRID_TREE"
echo "$(date -u +%FT%TZ) start $(git describe --always --dirty) goals of $src" >> "$dir/log"
ALAN_DATA=$dir MUJOCO_GL=egl PYOPENGL_PLATFORM=egl ALAN_TORCH_THREADS=1 \
  "$LAB/.venv/bin/python" -m server.cli reproduce --preset paper --out "$dir/out" --targets "$target" \
  --methods "$method" --first-seed "$seed" --seeds 1 --goal-results "$dir/goals.csv" --features "${GOAL_FEATURES:-tcn}" \
  >> "$dir/log" 2>&1 || rc=$?
echo "$(date -u +%FT%TZ) exit ${rc:-0}" >> "$dir/log"
