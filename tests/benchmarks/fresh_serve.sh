#!/bin/bash
# A fresh clone's first `serve` (README's first command), timed to `/ready` 200: the lead's
# cold-start reruns in docs/benchmarks.md.
#
#   git clone -q /path/to/checkout /tmp/fresh && cd /tmp/fresh && git checkout -q COMMIT
#   python3 -m venv .venv && .venv/bin/pip install -q -e .       # as README's first command
#   tests/benchmarks/fresh_serve.sh /tmp/fresh [PORT]
#
# Each run removes the clone's __pycache__ folders (outside .venv), compiles into an empty
# NUMBA_CACHE_DIR and a fresh data folder, prints the seconds from `serve` to `/ready` 200 and
# the server's log without the `/ready` polls, then stops the server.
set -euo pipefail
DIR=$(cd "$1" && pwd)
PORT=${2:-8765}
cd "$DIR"
find . -path ./.venv -prune -o -name __pycache__ -type d -print | xargs rm -rf
NUMBA_CACHE_DIR=$(mktemp -d)
DATA=$(mktemp -d)
LOG=$(mktemp)
export NUMBA_CACHE_DIR
trap 'rm -rf "$NUMBA_CACHE_DIR" "$DATA" "$LOG"' EXIT
echo "== $(date +%T) $(cat /proc/loadavg) $(git -C "$DIR" log --oneline -1 | cut -c1-60)"
t0=$(date +%s.%N)
MISSION_ENERGY_DATA_DIR=$DATA .venv/bin/mission-energy serve --port "$PORT" >"$LOG" 2>&1 &
pid=$!
until [ "$(curl -s -o /dev/null -w '%{http_code}' "http://127.0.0.1:$PORT/ready")" = 200 ]; do
  if ! kill -0 "$pid" 2>/dev/null; then cat "$LOG"; echo "serve exited" >&2; exit 1; fi
  sleep 0.2
done
t1=$(date +%s.%N)
echo "ready after $(echo "$t1 - $t0" | bc) s"
kill "$pid"; wait "$pid" 2>/dev/null || true
grep -v 'GET /ready' "$LOG"
