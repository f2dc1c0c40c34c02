#!/usr/bin/env bash
# Build the evaluation grid's frozen checkout (docs/science.md §26): `8fecc00`, the code the grid's cells were
# judged at, plus only the CLI lines of `cfdf30b` that make `alan explore` / `alan reproduce` stop at a safe point
# with a checkpoint on SIGTERM (nothing a run computes differs). Idempotent: an existing checkout is kept.
# With PATCH commits, each one's changes under core/ and storage/ are applied on top, in order (a development
# test's option, whose default computes what 8fecc00 computes: docs/science.md §31's `163debd`,
# planner.initial_mean; §33's `591d895`, schedule.recent_fraction), three-way where the grid's file has moved on.
#
#   bash benchmarks/waves/frozen_tree.sh [DIR [PATCH...]]     (default /work/wt/grid7s, no patch)
#   bash benchmarks/waves/frozen_tree.sh /work/wt/grid7p 163debd
#   bash benchmarks/waves/frozen_tree.sh /work/wt/grid7r 163debd 591d895
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
dir=${1:-/work/wt/grid7s}
patches=("${@:2}")
if [ -d "$dir" ] && git -C "$dir" rev-parse --verify -q HEAD >/dev/null; then
  echo "$dir exists at $(git -C "$dir" rev-parse --short HEAD)"
  exit 0
fi
cd "$repo"
git worktree add --detach "$dir" 8fecc00 >/dev/null
git show cfdf30b:server/cli/_stopping.py > "$dir/server/cli/_stopping.py"
git diff cfdf30b~1 cfdf30b -- server/cli/explore.py server/cli/reproduce.py | git -C "$dir" apply
expected="server/cli/_stopping.py server/cli/explore.py server/cli/reproduce.py "
for patch in "${patches[@]}"; do
  git diff "$patch~1" "$patch" -- core/ storage/ | git -C "$dir" apply --3way
  expected="$expected $(git diff --name-only "$patch~1" "$patch" -- core/ storage/ | tr '\n' ' ')"
done
expected=$(printf '%s\n' $expected | sort -u | tr '\n' ' ')
# What differs from 8fecc00 must be the CLI (and the patch) only.
changed=$(git -C "$dir" status --porcelain | awk '{print $2}' | sort | tr '\n' ' ')
[ "$changed" = "$expected" ] || { echo "unexpected changes in $dir: $changed (expected $expected)" >&2; exit 1; }
echo "$dir: 8fecc00 + the CLI's stop${patches[*]:+ + core/ and storage/ of ${patches[*]}} ($changed)"
