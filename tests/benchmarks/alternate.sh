#!/bin/bash
# Run one benchmark alternately on an old export and on this checkout, with /proc/loadavg
# before each run: the lead's reruns in docs/benchmarks.md.
#
#   git archive COMMIT | tar -x -C /tmp/old        # the old side, a whole tree
#   tests/benchmarks/alternate.sh /tmp/old mc|eng|svc|single|block [PAIRS] [old-first]
#
# mc: bench_montecarlo.py --json --skip-service; eng: bench_engine.py --json;
# svc: bench_service.py --start-only --json; single / block: this checkout's ab_single.py on
# both sides (one long survey's best CPU time and energies / one 16-lane block's CPU ns per
# run-step). Both sides run with this checkout's .venv; the old one from its own folder (from
# /tmp for single and block), its engine first on the path. The first run of a fresh export
# compiles its kernels (numba caches them beside the sources): leave that run out.
set -euo pipefail
NEW=$(cd "$(dirname "$0")/../.." && pwd)
OLD=$(cd "$1" && pwd)
PY=$NEW/.venv/bin/python
case $2 in
  svc) args="tests/benchmarks/bench_service.py --start-only --json";;
  mc) args="tests/benchmarks/bench_montecarlo.py --json --skip-service";;
  eng) args="tests/benchmarks/bench_engine.py --json";;
  single) args="$NEW/tests/benchmarks/ab_single.py --repeats 9,4";;  # this checkout's script
  block) args="$NEW/tests/benchmarks/ab_single.py --block";;  # on both sides (from /tmp)
  *) echo "which: mc, eng, svc, single or block" >&2; exit 2;;
esac
pairs=${3:-2}
sides="new old"
if [ "${4:-}" = old-first ]; then sides="old new"; fi
for _ in $(seq "$pairs"); do
  for side in $sides; do
    echo "== $side $(date +%T) $(cat /proc/loadavg)"
    if [ "$side" = new ]; then dir=$NEW; else dir=$OLD; fi
    case $2 in  # ab_single.py from /tmp, the side's engine first on the path
      single|block) (cd /tmp && PYTHONPATH=$dir $PY $args);;
      *) if [ "$side" = new ]; then (cd "$NEW" && $PY $args); else (cd "$OLD" && PYTHONPATH=$OLD $PY $args); fi;;
    esac
  done
done
echo "== end $(date +%T) $(cat /proc/loadavg)"
