#!/usr/bin/env bash
# Build the evaluation grid's frozen checkout (docs/science.md §26): `8fecc00`, the code the grid's cells were
# judged at, plus only the CLI lines of `cfdf30b` that make `alan explore` / `alan reproduce` stop at a safe point
# with a checkpoint on SIGTERM (nothing a run computes differs). Idempotent: an existing checkout is kept.
#
#   bash benchmarks/waves/frozen_tree.sh [DIR]     (default /work/wt/grid7s)
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-/work/wt/grid7s}
if [ -d "$dir" ] && git -C "$dir" rev-parse --verify -q HEAD >/dev/null; then
  echo "$dir exists at $(git -C "$dir" rev-parse --short HEAD)"
  exit 0
fi
cd "$repo"
git worktree add --detach "$dir" 8fecc00 >/dev/null
git show cfdf30b:server/cli/_stopping.py > "$dir/server/cli/_stopping.py"
git diff cfdf30b~1 cfdf30b -- server/cli/explore.py server/cli/reproduce.py | git -C "$dir" apply
# What differs from 8fecc00 must be the CLI only.
changed=$(git -C "$dir" status --porcelain | awk '{print $2}' | sort | tr '\n' ' ')
[ "$changed" = "server/cli/_stopping.py server/cli/explore.py server/cli/reproduce.py " ] || {
  echo "unexpected changes in $dir: $changed" >&2; exit 1; }
echo "$dir: 8fecc00 + the CLI's stop ($changed)"
