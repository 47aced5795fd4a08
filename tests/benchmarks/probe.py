"""How fast this machine's core is right now, by a workload that never changes: a speed probe.

The same kernels have run from 155 to 195 ns per run-step on this machine within one afternoon
(docs/benchmarks.md, Session 20): a shared host lends its cores at different speeds at
different times. The load average does not show it (it counts this guest's processes, not the
host's). This probe times two fixed loops of fused multiply-adds (``engine.core.fastmath.fma``,
one ``vfmadd`` each), in CPU time, best of ``--repeats``:

* ``chain_ns``: one dependent chain, each fma waiting for the one before: its latency, so
  the core's clock. ``clock_ghz`` is 4 / ``chain_ns``, taking Zen 3's fma latency of 4 cycles
  from the published instruction tables (an estimate, not a reading of the clock: the KVM
  guest has no counters, and ``/proc/cpuinfo`` prints the nominal 2.45 GHz whatever the host
  boosts to; on a CPU without FMA, ``fma`` is a multiply and an add, and the estimate does not
  apply);
* ``spread_ns``: eight independent chains in one loop: the core's fma throughput per
  operation (two pipes, eight chains of latency 4: half a cycle each at best), which a busy
  sibling thread on the host would share.

Beside a benchmark's figures, a probe slower than its usual value says the machine, not the
code, was slower then. ``python tests/benchmarks/probe.py [--json]``; ``targets.py`` runs it
before and after every round.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from engine._jit import njit
from engine.core.fastmath import fma

#: Multiply-adds per timed call of each loop.
N_FMA = 20_000_000


@njit
def _chain(n: int, x: float) -> float:
    """``n`` dependent fma: each one's input is the one before's result."""
    for _ in range(n):
        x = fma(x, 0.999999999, 1e-9)
    return x


@njit
def _spread(n: int, x: float) -> float:
    """``n`` fma in eight independent chains, interleaved."""
    a0 = a1 = a2 = a3 = a4 = a5 = a6 = a7 = x
    for _ in range(n // 8):
        a0 = fma(a0, 0.999999999, 1e-9)
        a1 = fma(a1, 0.999999998, 1e-9)
        a2 = fma(a2, 0.999999997, 1e-9)
        a3 = fma(a3, 0.999999996, 1e-9)
        a4 = fma(a4, 0.999999995, 1e-9)
        a5 = fma(a5, 0.999999994, 1e-9)
        a6 = fma(a6, 0.999999993, 1e-9)
        a7 = fma(a7, 0.999999992, 1e-9)
    return a0 + a1 + a2 + a3 + a4 + a5 + a6 + a7


def _best_ns(kernel: object, repeats: int) -> float:
    """Best CPU time of ``repeats`` calls, ns per fma."""
    best = float("inf")
    for _ in range(repeats):
        t = time.process_time()
        kernel(N_FMA, 1.0)  # type: ignore[operator]
        best = min(best, time.process_time() - t)
    return best / N_FMA * 1e9


def probe(repeats: int = 5) -> dict[str, float]:
    """``chain_ns``, ``clock_ghz`` and ``spread_ns`` (module docstring), and the load average."""
    _chain(8, 1.0), _spread(8, 1.0)  # compile or load, outside the timing
    chain_ns = _best_ns(_chain, repeats)
    return {"chain_ns": round(chain_ns, 4), "clock_ghz": round(4.0 / chain_ns, 3),
            "spread_ns": round(_best_ns(_spread, repeats), 4),
            "load_average": round(os.getloadavg()[0], 2)}  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    figures = probe(args.repeats)
    if args.json:
        print(json.dumps(figures))
    else:
        for key, value in figures.items():
            print(f"{key}: {value}")


if __name__ == "__main__":
    main()
