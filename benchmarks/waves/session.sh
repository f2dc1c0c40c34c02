# Sourced by cell.sh and dev.sh (with their arguments): LAB and GRID_TREE, then the run re-executed in a session
# of its own whose autogroup runs at nice ALAN_NICE (default 10). This machine schedules by autogroup, so a plain
# nice counts only against the processes of the same session (docs/science.md §26).
# Change the scripts here by replacing the file (write a new one, `mv` it over), never in place: a running bash
# reads its script as it goes, so an in-place edit changes what a running cell or dev run does next.
LAB=${LAB:-$(cd "$(dirname "$0")/../.." && pwd)}
GRID_TREE=${GRID_TREE:-/work/wt/grid7s}
if [ -z "${ALAN_CELL_SESSION:-}" ]; then
  ALAN_CELL_SESSION=1 exec setsid bash "$0" "$@"
fi
echo "${ALAN_NICE:-10}" > /proc/self/autogroup 2>/dev/null || renice -n "${ALAN_NICE:-10}" $$ >/dev/null

# Leave a run alone that is still going (a session that finds the machine of the last one, docs/science.md §29):
# exit 0 if some process already runs with ALAN_DATA=DIR, so that a second one never resumes the same store.
refuse_if_running() {
  local environ pids=()
  for environ in /proc/[0-9]*/environ; do
    { tr '\0' '\n' < "$environ" | grep -qx "ALAN_DATA=$1"; } 2>/dev/null && pids+=("$(basename "$(dirname "$environ")")")
  done
  if [ ${#pids[@]} -gt 0 ]; then
    echo "running already (pid ${pids[*]}): $1" >&2
    exit 0
  fi
}
