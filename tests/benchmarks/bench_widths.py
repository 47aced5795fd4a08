"""CPU time per lane-step of the block kernel compiled at several lane counts (issue 15, §5d).

Every width flies the same 16 disturbed long-survey runs (``ab_inproc.block_args``: the
Monte-Carlo's draws, output at 1 Hz, ``--seconds`` of flight each, so that every lane flies
the same number of steps): W = 16 in one call, W = 8 in two, ..., W = 1 in sixteen (``--runs``
more, a multiple of every width: W = 24 and 32 need 96). The
widths take turns, round after round, in one process (the load is shared alike); the figure
is the median (and best) CPU time of a round's 16 runs per lane-step, and its ratio to W = 16::

    .venv/bin/python tests/benchmarks/bench_widths.py --dt 0.001 --seconds 20 --rounds 9
    .venv/bin/python tests/benchmarks/bench_widths.py --dt 0.01 --seconds 120 --rounds 15
    .venv/bin/python tests/benchmarks/bench_widths.py --widths 16,24,32 --runs 96 --rounds 7

Widths other than this checkout's entry points (``fly`` W = 1, ``fly_quad``, ``fly_block``)
are compiled here as throwaway entry points (``engine.core.loop.lanes_kernel``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
for _arg in sys.argv:  # --llvm="-opt ...": process-wide, before the first compile (fresh cache!)
    if _arg.startswith("--llvm="):
        import llvmlite.binding as _llvm

        for _opt in _arg.split("=", 1)[1].split():
            _llvm.set_option("", _opt)

from ab_inproc import block_args  # noqa: E402

from engine.core import loop  # noqa: E402


def kernels() -> dict[int, object]:
    """The entry point per width: the checkout's where it has one."""
    found: dict[int, object] = {1: loop.fly, 16: loop.fly_block}
    for w in (2, 4, 8, 24, 32):  # throwaway entry points (this checkout's: a literal W)
        found[w] = loop.lanes_kernel(w, f"fly{w}")
    quad = getattr(loop, "fly_quad", None)
    if quad is not None:
        found[getattr(loop, "QUAD_LANES", 4)] = quad
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--widths", default="1,2,4,8,16")
    parser.add_argument("--runs", type=int, default=16, help="runs flown by every width")
    parser.add_argument("--llvm", default="", help="LLVM options (use a fresh NUMBA_CACHE_DIR)")
    a = parser.parse_args()
    _f, args, lane_steps = block_args("engine", a.dt, a.seconds, lanes=a.runs)
    runs, flight, outputs, _r0 = args
    widths = [int(w) for w in a.widths.split(",")]
    table = kernels()
    times: dict[int, list[float]] = {w: [] for w in widths}
    t0 = time.perf_counter()
    for w in widths:  # compile (or load) each width first
        table[w](runs, flight, outputs, 0)  # type: ignore[operator]
    compile_s = time.perf_counter() - t0
    for _ in range(a.rounds):
        for w in widths:
            kernel = table[w]
            c0 = time.process_time()
            for r0 in range(0, a.runs, w):
                kernel(runs, flight, outputs, r0)  # type: ignore[operator]
            times[w].append(time.process_time() - c0)
    med = {w: statistics.median(t) / lane_steps * 1e9 for w, t in times.items()}
    out = {
        "dt_s": a.dt,
        "seconds": a.seconds,
        "rounds": a.rounds,
        "runs": a.runs,
        "unit": "ns per lane-step (CPU), median of rounds",
        "median_ns": med,
        "best_ns": {w: min(t) / lane_steps * 1e9 for w, t in times.items()},
        "over_w16": {w: med[w] / med[16] for w in widths} if 16 in med else {},
        "first_calls_s": compile_s,
        "llvm": a.llvm,
        "load_average": os.getloadavg()[0],
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
