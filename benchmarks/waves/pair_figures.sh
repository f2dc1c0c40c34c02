#!/usr/bin/env bash
# After one of docs/science.md §24's pairs has finished (both arms of TARGET, SEED; dev.sh's logs end "exit 0"):
# its per-run counts into docs/results/dev_weighting_runs.csv (the decision command, over every finished store
# here) and its dense figures, what moved per 25 explored and the term spreads under docs/results/dev9/, since
# the stores go with the machine.
#
#   bash benchmarks/waves/pair_figures.sh TARGET SEED
set -euo pipefail
if [ $# -ne 2 ]; then
  echo "usage: $0 TARGET SEED" >&2
  exit 2
fi
LAB=${LAB:-$(cd "$(dirname "$0")/../.." && pwd)}
target=$1 seed=$2
cd "$LAB"
dbs=()
for arm in current balanced; do
  dir=data/dev9/$target-$seed-$arm
  if ! grep -q " exit 0$" "$dir/log" 2>/dev/null; then
    echo "not finished: $dir" >&2
    exit 1
  fi
  dbs+=("$dir/alan.db")
done
python=.venv/bin/python
out=docs/results/dev9
for db in "${dbs[@]}"; do
  $python -m benchmarks.dense_figures --db "$db" --out "$out/$(basename "$(dirname "$db")")_dense.csv"
done
$python -m benchmarks.what_moved --db "${dbs[@]}" --block 25 --out "$out/$target-${seed}_moved_blocks.csv"
$python -m benchmarks.term_spreads --db "${dbs[@]}" --block 25 --out "$out/$target-${seed}_term_spreads.csv"
$python -m benchmarks.weighting_decision --db data/dev9/*/alan.db --runs docs/results/dev_weighting_runs.csv \
  --out docs/results/dev_weighting_decision.csv
