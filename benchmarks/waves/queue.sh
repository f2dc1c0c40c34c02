#!/usr/bin/env bash
# Keep a machine's slots filled from a list of runs (docs/reproduction.md): each line of FILE is one run's command
# line, relative to this folder (`cell.sh grid10 fridge alan 2`, or with its environment first: `DEV_WAVE=dev11
# GRID_TREE=/work/wt/grid7p dev.sh fridge 11 current`); blank lines and lines starting with # are skipped. A line
# starts once fewer than SLOTS lab runs are going on the machine, counting every process whose environment has
# ALAN_DATA under $LAB/data/, this queue's or not, except those niced above 10 (runs that take only what the others
# leave, ALAN_NICE=19: session.sh nices their autogroup, or the process where the kernel has no autogroups). Lines go in order, one at a time; a run that is finished already or still
# going exits at once (cell.sh and dev.sh check), so the same queue can be started again after a session's end.
#
#   nohup bash benchmarks/waves/queue.sh SLOTS FILE >> data/queue.log 2>&1 &
#
# LAB as in cell.sh; QUEUE_POLL_S: seconds between counts (default 30); QUEUE_SETTLE_S: seconds a started line is
# given to show up in the count before the next is considered (default 20). QUEUE_UNTIL: a time (anything `date -d`
# reads, e.g. 2026-12-24T18:30Z) after which no line starts: on a machine that goes with its session, a run started
# too late to finish is lost (docs/science.md §27), and only takes CPU from those that can; the runs going are left
# to finish, and the lines not started are printed.
set -euo pipefail
if [ $# -ne 2 ] || ! [[ $1 =~ ^[1-9][0-9]*$ ]] || [ ! -r "$2" ]; then
  echo "usage: $0 SLOTS FILE  (SLOTS a positive integer, FILE readable)" >&2
  exit 2
fi
slots=$1 file=$2
here=$(cd "$(dirname "$0")" && pwd)
LAB=${LAB:-$(cd "$here/../.." && pwd)}
poll=${QUEUE_POLL_S:-30} settle=${QUEUE_SETTLE_S:-20}
until_s=
if [ -n "${QUEUE_UNTIL:-}" ]; then
  until_s=$(date -d "$QUEUE_UNTIL" +%s 2>/dev/null) || { echo "QUEUE_UNTIL: not a time: $QUEUE_UNTIL" >&2; exit 2; }
fi

# Lab runs going now: distinct ALAN_DATA stores under $LAB/data/ (a run's threads and helpers share one) of
# processes niced 10 or below. A process's niceness is the larger of its autogroup's (where the kernel has
# autogroups: this machine schedules by them) and its own (field 19 of /proc/PID/stat, the only one where there
# are none, as on CI). Read with bash's builtins only (no process per /proc entry).
running() {
  local environ entry line nice stat
  local -a vars fields
  local -A stores=()
  for environ in /proc/[0-9]*/environ; do
    mapfile -d '' vars 2>/dev/null < "$environ" || continue
    for entry in "${vars[@]}"; do
      [[ $entry == "ALAN_DATA=$LAB/data/"* ]] || continue
      read -r stat 2>/dev/null < "${environ%/environ}/stat" || break
      # After "PID (COMM) ", whose COMM may hold spaces and parentheses: field 3 is index 0, so nice is index 16.
      read -r -a fields <<< "${stat##*) }"
      nice=${fields[16]:-}
      [[ $nice =~ ^-?[0-9]+$ ]] || break
      if read -r line 2>/dev/null < "${environ%/environ}/autogroup"; then
        line=${line##* }
        [[ $line =~ ^-?[0-9]+$ ]] && [ "$line" -gt "$nice" ] && nice=$line
      fi
      [ "$nice" -le 10 ] && stores[${entry#ALAN_DATA=}]=1
      break
    done
  done
  echo "${#stores[@]}"
}

while IFS= read -r line || [ -n "$line" ]; do
  [[ -z ${line//[[:space:]]/} || $line =~ ^[[:space:]]*# ]] && continue
  while going=$(running) && [ "$going" -ge "$slots" ]; do sleep "$poll"; done
  if [ -n "$until_s" ] && [ "$(date +%s)" -ge "$until_s" ]; then
    echo "$(date -u +%FT%TZ) past QUEUE_UNTIL ($QUEUE_UNTIL), not started: $line"
    while IFS= read -r line || [ -n "$line" ]; do
      [[ -z ${line//[[:space:]]/} || $line =~ ^[[:space:]]*# ]] || echo "not started: $line"
    done
    wait
    exit 0
  fi
  echo "$(date -u +%FT%TZ) start: $line  ($going of $slots slots taken before it)"
  # Words of the line: leading NAME=VALUE words are its environment, the next its script (in this folder unless
  # it names a path), the rest the script's arguments.
  read -r -a words <<< "$line"
  assignments=()
  while [ ${#words[@]} -gt 0 ] && [[ ${words[0]} =~ ^[A-Za-z_][A-Za-z0-9_]*= ]]; do
    assignments+=("${words[0]}") words=("${words[@]:1}")
  done
  if [ ${#words[@]} -eq 0 ]; then
    echo "$(date -u +%FT%TZ) skipped, no script: $line" >&2
    continue
  fi
  script=${words[0]}
  [[ $script == */* ]] || script=$here/$script
  env "${assignments[@]}" LAB="$LAB" bash "$script" "${words[@]:1}" < /dev/null &
  sleep "$settle"
done < "$file"
echo "$(date -u +%FT%TZ) queue done: every line started"
wait
