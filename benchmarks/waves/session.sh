# Sourced by cell.sh and dev.sh (with their arguments): LAB and GRID_TREE, then the run re-executed in a session
# of its own whose autogroup runs at nice ALAN_NICE (default 10). This machine schedules by autogroup, so a plain
# nice counts only against the processes of the same session (docs/science.md §26).
LAB=${LAB:-$(cd "$(dirname "$0")/../.." && pwd)}
GRID_TREE=${GRID_TREE:-/work/wt/grid7s}
if [ -z "${ALAN_CELL_SESSION:-}" ]; then
  ALAN_CELL_SESSION=1 exec setsid bash "$0" "$@"
fi
echo "${ALAN_NICE:-10}" > /proc/self/autogroup 2>/dev/null || renice -n "${ALAN_NICE:-10}" $$ >/dev/null
