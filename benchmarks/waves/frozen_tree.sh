#!/usr/bin/env bash
# Build the evaluation grid's frozen checkout (docs/science.md §26): `8fecc00`, the code the grid's cells were
# judged at, plus only the CLI lines of `cfdf30b` that make `alan explore` / `alan reproduce` stop at a safe point
# with a checkpoint on SIGTERM (nothing a run computes differs). Idempotent: an existing checkout is kept.
# With a PATCH commit, that commit's changes under core/explore/ are applied on top (a development test's option,
# docs/science.md §31: `163debd`, planner.initial_mean, whose default computes what 8fecc00 computes).
#
#   bash benchmarks/waves/frozen_tree.sh [DIR [PATCH]]     (default /work/wt/grid7s, no patch)
#   bash benchmarks/waves/frozen_tree.sh /work/wt/grid7p 163debd
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-/work/wt/grid7s}
patch=${2:-}
if [ -d "$dir" ] && git -C "$dir" rev-parse --verify -q HEAD >/dev/null; then
  echo "$dir exists at $(git -C "$dir" rev-parse --short HEAD)"
  exit 0
fi
cd "$repo"
git worktree add --detach "$dir" 8fecc00 >/dev/null
git show cfdf30b:server/cli/_stopping.py > "$dir/server/cli/_stopping.py"
git diff cfdf30b~1 cfdf30b -- server/cli/explore.py server/cli/reproduce.py | git -C "$dir" apply
expected="server/cli/_stopping.py server/cli/explore.py server/cli/reproduce.py "
if [ -n "$patch" ]; then
  git diff "$patch~1" "$patch" -- core/explore/ | git -C "$dir" apply
  expected=$(printf '%s\n' $expected $(git diff --name-only "$patch~1" "$patch" -- core/explore/) | sort | tr '\n' ' ')
fi
# What differs from 8fecc00 must be the CLI (and the patch) only.
changed=$(git -C "$dir" status --porcelain | awk '{print $2}' | sort | tr '\n' ' ')
[ "$changed" = "$expected" ] || { echo "unexpected changes in $dir: $changed (expected $expected)" >&2; exit 1; }
echo "$dir: 8fecc00 + the CLI's stop${patch:+ + core/explore of $patch} ($changed)"
