"""Engine benchmark: the paper's long mission at dt = 1 ms and in fast mode, compile times.

Run ``python tests/benchmarks/bench_engine.py`` (a table) or with ``--json`` (one JSON object).
Wall times are the best of ``--repeat`` warm runs on one core; compile times are measured in
fresh subprocesses, cold with an empty numba cache and again with that cache filled.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

from engine import FAST_OPTIONS, M690A, SimOptions, simulate
from engine.reference import LONG_SURVEY

_FIRST_CALL = (
    "import time, numpy as np\n"
    "t0 = time.perf_counter()\n"
    "from engine import M690A, MissionSpec, SimOptions, simulate\n"
    "simulate(MissionSpec(np.array([[0.0, 0.0, -2.0]])), M690A, options=SimOptions(dt_s=0.01))\n"
    "print(time.perf_counter() - t0)\n"
)


def _first_call_s(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return float(out.stdout.strip())


def _best(options: SimOptions, repeat: int):
    best, result = float("inf"), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options)
        best = min(best, time.perf_counter() - t0)
    return best, result


def measure(repeat: int = 3) -> dict[str, float | str]:
    """All figures of the benchmark."""
    with tempfile.TemporaryDirectory() as cache:
        cold = _first_call_s(cache)
        cached = _first_call_s(cache)
    simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, FAST_OPTIONS)  # warm up
    full_s, full = _best(SimOptions(), repeat)
    fast_s, fast = _best(FAST_OPTIONS, repeat)
    every_s, every = _best(SimOptions(controller_rate_hz=None), 1)
    assert full is not None and fast is not None and every is not None
    return {
        "long_mission_s": full_s,
        "long_mission_steps": full.steps,
        "ns_per_step": full_s / full.steps * 1e9,
        "steps_per_s": full.steps / full_s,
        "controller_every_step_s": every_s,
        "controller_rate_energy_diff_pct": 100 * (full.energy_j / every.energy_j - 1),
        "fast_dt_s": FAST_OPTIONS.dt_s,
        "fast_mission_s": fast_s,
        "fast_speedup": full_s / fast_s,
        "fast_energy_diff_pct": 100 * (fast.energy_j / full.energy_j - 1),
        "compile_cold_s": cold,
        "compile_cached_s": cached,
        "outcome": full.outcome,
        "energy_j": full.energy_j,
        "flight_time_s": full.flight_time_s,
        "final_soc_pct": full.final_soc_pct,
        "min_voltage_v": full.min_voltage_v,
        "max_current_a": full.max_current_a,
        "realtime_factor": full.flight_time_s / full_s,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    figures = measure(args.repeat)
    if args.json:
        print(json.dumps(figures))
        return
    for key, value in figures.items():
        print(f"{key:34s} {value:.6g}" if isinstance(value, float) else f"{key:34s} {value}")


if __name__ == "__main__":
    main()
