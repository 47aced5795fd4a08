"""A/B of one long-survey run between two checkouts: best CPU time of ``simulate``.

Run it alternately with each checkout's engine first on the path, from a folder without an
``engine`` of its own (as ``ab_kernel.py``)::

    cd /tmp && PYTHONPATH=/tmp/A python /path/to/tests/benchmarks/ab_single.py

``--profile``: instead, cProfile of 5 calls at the fast step after a warm-up, the own time
(ms per call) of the functions around the kernel (docs/performance.md §5c).
``--block``: instead, CPU ns per run-step of one 16-lane ``fly_block`` call (``--dt``,
``--seconds`` of flight, best and median of ``--calls``). Both modes also serve a setting that
is process-wide (``engine._jit``'s code model), which ``ab_inproc.py`` cannot compare:
``tests/benchmarks/alternate.sh OLD single|block`` runs this script on both sides.
``--wind-lanes``: the kernel's copy of a 16-lane block's turbulence (``loop._wind_lanes``),
best thread CPU of 7, for series of the long survey's time limit and first horizon and
around 32 MiB (glibc's largest mmap threshold), with the noise draws and the filter of one
run at those lengths.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import pstats
import time
from collections.abc import Callable
from functools import partial

import numpy as np

import engine
from engine.api import FAST_OPTIONS, SimOptions, simulate
from engine.presets import M690A
from engine.reference import LONG_SURVEY

#: The functions ``--profile`` reports, by name (the flight kernel is ``lanes_kernel``'s closure
#: ``kernel``, the seeded noise draws ``standard_normal_fill``).
PROFILED = ("kernel", "<genexpr>", "stack", "standard_normal_fill",
            "dryden_ned", "waypoint_passes", "pass_indices", "copy", "simulate")  # fmt: skip


def _run(options: SimOptions) -> None:
    simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options)


def _run_energy(options: SimOptions) -> str:
    return repr(simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, options).energy_j)


def ab(repeats: tuple[int, int] = (7, 3)) -> dict[str, object]:
    _run(FAST_OPTIONS)  # compile or load
    out: dict[str, object] = {"engine": engine.__file__}
    for name, options, repeat in (("fast", FAST_OPTIONS, repeats[0]),
                                  ("dt1ms", SimOptions(), repeats[1])):  # fmt: skip
        best = float("inf")
        for _ in range(repeat):
            t0 = time.process_time()
            _run(options)
            best = min(best, time.process_time() - t0)
        out[f"{name}_cpu_s"] = best
        out[f"{name}_energy_j"] = _run_energy(options)  # the bits, to compare the sides
    out["load_average"] = os.getloadavg()[0]
    return out


def block(dt_s: float, seconds: float, calls: int) -> dict[str, object]:
    """CPU ns per run-step of one 16-lane ``fly_block`` call (``ab_inproc.block_args``: 16
    disturbed long-survey runs, ``seconds`` of flight each), best and median of ``calls``."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from ab_inproc import block_args

    fly, args, run_steps = block_args("engine", dt_s, seconds)
    fly(*args)  # compile or load
    times = []
    for _ in range(calls):
        t0 = time.process_time()
        fly(*args)
        times.append((time.process_time() - t0) / run_steps * 1e9)
    return {"engine": engine.__file__, "dt_s": dt_s, "seconds": seconds,
            "best_ns": min(times), "median_ns": float(np.median(times)),
            "load_average": os.getloadavg()[0]}  # fmt: skip


def profile(calls: int = 5) -> dict[str, object]:
    _run(FAST_OPTIONS)
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(calls):
        _run(FAST_OPTIONS)
    prof.disable()
    out: dict[str, object] = {"engine": engine.__file__, "load_average": os.getloadavg()[0]}
    for (path, _line, name), (_cc, _nc, own, cum, _callers) in pstats.Stats(prof).stats.items():
        if name in PROFILED:
            out[f"{os.path.basename(path)}:{name}"] = {"own_ms": round(own / calls * 1e3, 2),
                                                       "cum_ms": round(cum / calls * 1e3, 2)}
    return out


def _best_ms(call: Callable[[], object], reps: int = 7) -> float:
    call()
    times = []
    for _ in range(reps):
        c0 = time.thread_time()
        call()
        times.append(time.thread_time() - c0)
    return round(min(times) * 1e3, 3)


def wind_lanes() -> dict[str, object]:
    from engine.core.loop import _wind_lanes
    from engine.core.wind import dryden_filters, dryden_ned, dryden_scales
    from engine.turbulence import draw_streams

    run, mean = np.arange(16), np.zeros((16, 3))
    ad, ld, c, l0 = dryden_filters(*dryden_scales(30.0, 7.0), 12.0, 0.02)
    out: dict[str, object] = {"engine": engine.__file__, "load_average": os.getloadavg()[0]}
    from engine.api import first_horizon_s, nominal_duration_s, time_limit_s
    from engine.navigation import flight_route
    from engine.turbulence import noise_need

    route = flight_route(LONG_SURVEY.mission, M690A)
    nominal = nominal_duration_s(route, M690A)
    t_max = time_limit_s(SimOptions(), route, M690A, nominal)
    whole = noise_need(LONG_SURVEY.wind, t_max)
    first = noise_need(LONG_SURVEY.wind, first_horizon_s(nominal, t_max))
    assert whole is not None and first is not None
    out["nominal_s"], out["time_limit_s"] = nominal, t_max
    for n in (whole.n, first.n, 87_300, 87_500):  # time limit, first horizon, 32 MiB each side
        turb = np.zeros((16, n, 3))
        series = np.empty((n, 3))
        streams = draw_streams((1, 2, 3), n)
        out[str(n)] = {
            "block_copy_mib": round((n + 1) * 48 * 8 / 2**20, 2),
            "wind_lanes_16_ms": _best_ms(partial(_wind_lanes, mean, turb, run, 16)),
            "draw_streams_ms": _best_ms(partial(draw_streams, (1, 2, 3), n)),
            "dryden_ned_ms": _best_ms(partial(dryden_ned, ad, ld, c, l0, streams, 0.6, 0.8,
                                              series)),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--wind-lanes", action="store_true")
    parser.add_argument("--block", action="store_true", help="the 16-lane block instead")
    parser.add_argument("--dt", type=float, default=0.001, help="--block: the step (s)")
    parser.add_argument("--seconds", type=float, default=30.0, help="--block: flight (s)")
    parser.add_argument("--calls", type=int, default=5, help="--block: timed calls")
    parser.add_argument("--repeats", default="7,3", help="best of: fast step, 1 ms")
    args = parser.parse_args()
    if args.profile:
        print(json.dumps(profile()))
    elif args.wind_lanes:
        print(json.dumps(wind_lanes()))
    elif args.block:
        print(json.dumps(block(args.dt, args.seconds, args.calls)))
    else:
        fast, dt1ms = (int(n) for n in args.repeats.split(","))
        print(json.dumps(ab((fast, dt1ms))))


if __name__ == "__main__":
    main()
