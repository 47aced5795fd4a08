"""A/B of the block kernel in ONE process: an old engine and this checkout's, called alternately.

On the shared 2-core machine, CPU time per call moves ±30 % between processes minutes apart
(docs/performance.md), more than most kernel changes. Here both kernels fly the same 16 runs in
the same process, call after call (A, B, A, B, ...), so that both see the same load; the
figures are the best and the median CPU time per run-step of each::

    git archive main engine | tar -x -C /tmp/mcA
    .venv/bin/python tests/benchmarks/ab_inproc.py --a /tmp/mcA [--dt 0.001] [--seconds 5]

The old engine is copied to a temporary folder as the package ``engine_ab_a`` (its imports
rewritten), so that it compiles and caches its kernels apart from this checkout's. ``--single``
times ``simulate`` of the long survey instead (one lane, the scalar path); ``--mc N`` the whole
``run_monte_carlo`` of N disturbed long surveys on one thread (turbulence and unpacking
included; ``--threads T`` on T threads, ``--wall`` timed by the wall clock); ``--phase NAME``
one phase of a step (``engine.core.profile.PHASES``: control, guidance, derivatives, ...)
repeated ``--reps`` times on the same 16 lanes, ns per lane and
call (the screen for a change that touches one phase only). ``--turb-samples N`` (block) repeats
each run's turbulence to N samples: the series of a longer mission (the kernel's copy of it).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

ALIAS = "engine_ab_a"


def load_copy(src: Path) -> ModuleType:
    """The engine at ``src`` (a folder holding ``engine/``) imported as :data:`ALIAS`."""
    # A fixed folder per source, files rewritten only where they differ: numba's cache is keyed
    # on the file's path and time stamp, so a second A/B loads A's kernels instead of compiling.
    tag = hashlib.sha256(str(src.resolve()).encode()).hexdigest()[:12]
    root = Path(tempfile.gettempdir()) / f"ab_inproc_{tag}"
    for path in (src / "engine").rglob("*.py"):
        text = path.read_text()
        text = re.sub(r"\bfrom engine([. ])", rf"from {ALIAS}\1", text)
        text = re.sub(r"\bimport engine\b", f"import {ALIAS}", text)
        target = root / ALIAS / path.relative_to(src / "engine")
        if not target.exists() or target.read_text() != text:
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text)
    sys.path.insert(0, str(root))
    return importlib.import_module(ALIAS)


def block_args(pkg: str, dt_s: float, seconds: float, turb_samples: int = 0,
               lanes: int = 0) -> tuple[Any, tuple[Any, ...], int]:  # fmt: skip
    """``fly_block`` of package ``pkg`` and its arguments for 16 (or ``lanes``) disturbed
    long-survey runs (their turbulence series repeated to ``turb_samples`` samples where that
    is longer: the series a longer mission's block carries)."""
    api = importlib.import_module(f"{pkg}.api")
    L = importlib.import_module(f"{pkg}.core.layout")
    loop = importlib.import_module(f"{pkg}.core.loop")
    inputs = importlib.import_module(f"{pkg}.core.inputs")
    mc = importlib.import_module(f"{pkg}.montecarlo")
    nav = importlib.import_module(f"{pkg}.navigation")
    presets = importlib.import_module(f"{pkg}.presets")
    scenarios = importlib.import_module(f"{pkg}.scenarios")
    lanes, vehicle = lanes or loop.LANES, presets.M690A
    scenario = scenarios.SCENARIOS["long-survey-all"]
    table = mc.draw_runs(scenario.spec(runs=lanes), vehicle, scenario.wind)
    options = api.SimOptions(dt_s=dt_s, max_flight_time_s=seconds, output_rate_hz=1.0)
    mission = scenario.mission
    route = nav.flight_route(mission, vehicle)
    runs = [api.prepare_run(mission, route, *table.inputs(k)[:2], options, table.inputs(k)[2])
            for k in range(lanes)]  # fmt: skip
    ctrl_every, out_every = api.step_periods(options)
    turb = np.zeros((lanes, max(turb_samples, *(r.turb.shape[0] for r in runs)), 3))
    for i, r in enumerate(runs):
        reps = -(-turb.shape[1] // max(r.turb.shape[0], 1))
        turb[i] = np.tile(r.turb, (reps, 1))[: turb.shape[1]] if turb_samples else 0.0
        turb[i, : r.turb.shape[0]] = r.turb
    max_steps = np.array([r.max_steps for r in runs], dtype=np.int64)
    out = np.full((lanes, int(max_steps.max()) // out_every + 2, L.NOUT), np.nan)
    args = (
        inputs.run_arrays(np.stack([r.state0 for r in runs]), np.stack([r.vp for r in runs]),
                          np.stack([r.gains for r in runs]),
                          np.stack([r.wind_mean for r in runs]), turb,
                          np.array([r.state0[L.S_PSI] for r in runs]),
                          np.stack([r.accel for r in runs]),
                          np.stack([r.landing for r in runs]), max_steps),
        inputs.flight_config(route, mission.lookahead_m, mission.waypoint_radius_m,
                             scenario.wind.turbulence_dt_s, dt_s, ctrl_every, out_every),
        inputs.outputs(out, np.zeros((lanes, L.NY)), np.zeros(lanes + 1), 1),
        0,
    )  # fmt: skip
    return loop.fly_block, args, int(max_steps.max()) * lanes


def single_call(pkg: str, dt_s: float) -> tuple[Any, tuple[Any, ...], int]:
    """``simulate`` of the long survey in package ``pkg``, and its arguments."""
    api = importlib.import_module(f"{pkg}.api")
    presets = importlib.import_module(f"{pkg}.presets")
    ref = importlib.import_module(f"{pkg}.reference").LONG_SURVEY
    return api.simulate, (ref.mission, presets.M690A, ref.wind, api.SimOptions(dt_s=dt_s)), 1


def mc_call(pkg: str, dt_s: float, runs: int,
            threads: int = 1) -> tuple[Any, tuple[Any, ...], int]:  # fmt: skip
    """``run_monte_carlo`` of ``runs`` disturbed long surveys in package ``pkg`` on
    ``threads`` threads."""
    api = importlib.import_module(f"{pkg}.api")
    mc = importlib.import_module(f"{pkg}.montecarlo")
    presets = importlib.import_module(f"{pkg}.presets")
    scenario = importlib.import_module(f"{pkg}.scenarios").SCENARIOS["long-survey-all"]

    def call() -> None:
        options, spec = api.SimOptions(dt_s=dt_s), scenario.spec(runs=runs)
        mc.run_monte_carlo(scenario.mission, presets.M690A, scenario.wind, options, spec,
                           threads=threads)  # fmt: skip

    return call, (), 1


def phase_call(pkg: str, dt_s: float, name: str, reps: int) -> tuple[Any, tuple[Any, ...], int]:
    """``repeat_phase`` of phase ``name`` in package ``pkg`` on the 16 lanes of
    :func:`block_args` (as ``bench_kernel_phases.lane_arrays`` lays them out)."""
    AP = importlib.import_module(f"{pkg}.core.autopilot")
    L = importlib.import_module(f"{pkg}.core.layout")
    G = importlib.import_module(f"{pkg}.core.guidance")
    prof = importlib.import_module(f"{pkg}.core.profile")
    _f, args, _n = block_args(pkg, dt_s, 1.0)
    runs, flight = args[0], args[1]
    W = importlib.import_module(f"{pkg}.core.loop").LANES
    s = np.ascontiguousarray(runs.state0.T).ravel()
    vp = np.ascontiguousarray(runs.vp.T).ravel()
    cmd = np.zeros(7 * W)
    cmd[: 4 * W] = s[L.S_OMEGA * W : (L.S_OMEGA + 4) * W]
    ap_in = np.zeros(AP.NP * W)
    ap_in[AP.P_GAINS * W : (AP.P_GAINS + L.NCHAN * L.NG) * W] = (
        np.ascontiguousarray(runs.gains.reshape(W, -1).T).ravel())  # fmt: skip
    ap_in[AP.P_ACCEL * W : (AP.P_ACCEL + 4) * W] = np.ascontiguousarray(runs.accel.T).ravel()
    gs = np.zeros((W, G.NGS))
    gs[:, G.G_LEG], gs[:, G.G_HOLD], gs[:, G.G_YAW] = 1.0, -1.0, runs.yaw0
    code = prof.PHASES.index(name)

    def call() -> None:
        prof.repeat_phase(code, reps, s.copy(), vp, cmd.copy(), ap_in.copy(),
                          np.zeros(AP.NMEM * W), gs.copy(), flight.route, runs.wind_mean,
                          runs.turb, flight.turb_dt, dt_s)  # fmt: skip

    return call, (), reps * W


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--a", type=Path, required=True, help="folder holding the old engine/")
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--pairs", type=int, default=60)
    parser.add_argument("--single", action="store_true")
    parser.add_argument("--mc", type=int, default=0, help="time run_monte_carlo of N runs")
    parser.add_argument("--threads", type=int, default=1, help="--mc: on this many threads")
    parser.add_argument("--wall", action="store_true", help="wall time, not CPU time")
    parser.add_argument("--phase", default="", help="time one phase (engine.core.profile)")
    parser.add_argument("--reps", type=int, default=20000, help="calls per --phase timing")
    parser.add_argument(
        "--turb-samples",
        type=int,
        default=0,
        help="block: each run's turbulence repeated to this many samples",
    )
    a = parser.parse_args()
    load_copy(a.a)
    sides = {}
    for name, pkg in (("A", ALIAS), ("B", "engine")):
        if a.phase:
            get = phase_call(pkg, a.dt, a.phase, a.reps)
        elif a.mc:
            get = mc_call(pkg, a.dt, a.mc, a.threads)
        else:
            get = (single_call(pkg, a.dt) if a.single
                   else block_args(pkg, a.dt, a.seconds, a.turb_samples))  # fmt: skip
        func, args, n = get
        func(*args)  # compile or load
        sides[name] = (func, args, n, [])
    clock = time.perf_counter if a.wall else time.process_time
    for _ in range(a.pairs):
        for func, args, _n, times in sides.values():
            t0 = clock()
            func(*args)
            times.append(clock() - t0)
    whole = a.single or a.mc > 0
    unit = 1.0 if whole else 1e9
    result: dict[str, object] = {
        "dt_s": a.dt,
        "pairs": a.pairs,
        "single": a.single,
        "mc_runs": a.mc,
        "threads": a.threads,
        "clock": "wall" if a.wall else "CPU",
        "phase": a.phase,
        "unit": (
            f"s per call ({'wall' if a.wall else 'CPU'})"
            if whole
            else "ns per lane and call (CPU)"
            if a.phase
            else "ns per run-step (CPU)"
        ),
    }
    for name, (_f, _a, n, times) in sides.items():
        result[f"{name}_best"] = min(times) / n * unit
        result[f"{name}_median"] = statistics.median(times) / n * unit
    result["B_over_A_median"] = result["B_median"] / result["A_median"]  # type: ignore[operator]
    result["load_average"] = os.getloadavg()[0]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
