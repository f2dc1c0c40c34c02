#!/usr/bin/env bash
# Stop every running cell (benchmarks/waves/cell.sh) and development run with SIGTERM, so that each saves a
# checkpoint at its next safe point, and wait for them to exit (at most 120 s).
pattern='server\.cli (reproduce|explore)'
pkill -TERM -f "$pattern" || { echo "nothing running"; exit 0; }
for _ in $(seq 120); do
  pgrep -f "$pattern" >/dev/null || { echo "stopped"; exit 0; }
  sleep 1
done
echo "still running after 120 s:" >&2
pgrep -af "$pattern" >&2
exit 1
