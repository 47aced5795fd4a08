"""Per-phase profile of the block kernel (16 lanes): where a step's time goes.

Lays out 16 disturbed runs of the Monte-Carlo long survey as ``engine.core.loop`` does, times
``n`` repetitions of each phase (``engine.core.profile``) in CPU time (``time.process_time``,
so other processes on a shared machine count less), and the whole kernel on the same 16 runs
(``fly_block``, the first ``--seconds`` of the flight). Each phase's cost per run-step is its
time per call / 16 lanes x calls per step (derivatives 4 per step; guidance and control once
per controller period). ``rest`` is the whole kernel minus the phases: the per-lane checks and
output of the time loop, and loop overhead.

Run ``python tests/benchmarks/bench_kernel_phases.py [--dt 0.001] [--seconds 60] [--json]``.
GFLOP/s: floating-point operations per run-step counted by hand from the source (an estimate,
:func:`flops_per_run_step`) over the measured time, against the issue's 23.6 GFLOP/s AVX2 peak.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from engine.api import SimOptions, prepare_run, step_periods
from engine.core import autopilot as AP
from engine.core import layout as L
from engine.core.guidance import G_HOLD, G_LEG, G_YAW, NGS
from engine.core.inputs import flight_config, outputs, run_arrays
from engine.core.loop import LANES, fly_block
from engine.montecarlo import draw_runs
from engine.navigation import flight_route
from engine.presets import M690A
from engine.scenarios import SCENARIOS

SCENARIO = SCENARIOS["long-survey-all"]
#: Floating-point operations of one run-step: an ESTIMATE counted by hand from the source (+, -,
#: *, /, sqrt, min/max and selects count 1): derivatives ~545 per evaluation (3 polynomial
#: sincos ~135, rotors, corrections and motors ~170, rigid body ~130, battery with the
#: polynomial exp ~65, the rest ~45), 4 per step; RK4 stage sums 260; wind 9; monitor 30; per
#: controller call, control ~450 (3 sincos, 12 PID channels ~216) and guidance ~40.
FLOPS_PER_STEP = 545 * 4 + 260 + 9 + 30
FLOPS_PER_CONTROL = 450 + 40


def flops_per_run_step(ctrl_every: int) -> float:
    """Estimated floating-point operations of one run-step (``FLOPS_PER_STEP``)."""
    return FLOPS_PER_STEP + FLOPS_PER_CONTROL / ctrl_every


#: AVX2 peak of one core as issue 15 states it: Zen 1 (2 FMA pipes x 2 doubles, 256-bit
#: operations split in two, x 2 flops x 2.95 GHz).
PEAK_GFLOPS = 23.6
#: This machine's CPU reports family 25 (Zen 3: two full 256-bit FMA pipes): 2 x 4 doubles x
#: 2 flops x 2.45 GHz (its BogoMIPS / 2), an estimate of its peak beside the issue's figure.
PEAK_ZEN3_GFLOPS = 39.2


def block_inputs(dt_s: float, seconds: float):
    """The kernel arguments of 16 disturbed runs, their flight cut at ``seconds``."""
    spec = SCENARIO.spec(runs=LANES)
    table = draw_runs(spec, M690A, SCENARIO.wind)
    options = SimOptions(dt_s=dt_s, max_flight_time_s=seconds, output_rate_hz=1.0)
    mission = SCENARIO.mission
    runs, winds = [], []
    route = flight_route(mission, M690A)
    for k in range(LANES):
        vehicle, wind, offset = table.inputs(k)
        runs.append(prepare_run(mission, route, vehicle, wind, options, offset))
        winds.append(wind)
    ctrl_every, out_every = step_periods(options)
    n_turb = max(r.turb.shape[0] for r in runs)
    turb = np.zeros((LANES, n_turb, 3))
    for i, r in enumerate(runs):
        turb[i, : r.turb.shape[0]] = r.turb
    max_steps = np.array([r.max_steps for r in runs], dtype=np.int64)
    out = np.full((LANES, int(max_steps.max()) // out_every + 2, L.NOUT), np.nan)
    args = (
        run_arrays(np.stack([r.state0 for r in runs]), np.stack([r.vp for r in runs]),
                   np.stack([r.gains for r in runs]), np.stack([r.wind_mean for r in runs]),
                   turb, np.array([r.state0[L.S_PSI] for r in runs]),
                   np.stack([r.accel for r in runs]), np.stack([r.landing for r in runs]),
                   max_steps),
        flight_config(route, mission.lookahead_m, mission.waypoint_radius_m,
                      winds[0].turbulence_dt_s, dt_s, ctrl_every, out_every),
        outputs(out, np.zeros((LANES, L.NY)), np.zeros(LANES + 1), 1),
        0,
    )  # fmt: skip
    return args, ctrl_every


def lane_arrays(args):
    """The block's flat lane arrays (one row of 16 lanes per quantity), as the kernel has them."""
    runs = args[0]
    state0, vp0, gains = runs.state0, runs.vp, runs.gains
    W = LANES
    s = np.ascontiguousarray(state0.T).ravel()
    vp = np.ascontiguousarray(vp0.T).ravel()
    cmd = np.zeros(7 * W)
    cmd[: 4 * W] = s[L.S_OMEGA * W : (L.S_OMEGA + 4) * W]
    ap_in = np.zeros(AP.NP * W)
    ap_in[AP.P_GAINS * W : (AP.P_GAINS + L.NCHAN * L.NG) * W] = (
        np.ascontiguousarray(gains.reshape(W, -1).T).ravel())  # fmt: skip
    ap_in[AP.P_ACCEL * W : (AP.P_ACCEL + 4) * W] = np.ascontiguousarray(runs.accel.T).ravel()
    gs = np.zeros((W, NGS))
    gs[:, G_LEG], gs[:, G_HOLD], gs[:, G_YAW] = 1.0, -1.0, runs.yaw0
    return s, vp, cmd, ap_in, np.zeros(AP.NMEM * W), gs


def measure(dt_s: float, seconds: float, repeat: int) -> dict[str, object]:
    from engine.core.profile import PHASES, repeat_phase  # here: block_inputs serves A/B runs

    args, ctrl_every = block_inputs(dt_s, seconds)
    fly_block(*args)  # compile or load
    steps = int(args[0].max_steps.max())
    kernel = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fly_block(*args)
        kernel = min(kernel, time.process_time() - t0)
    kernel_ns = kernel / (steps * LANES) * 1e9
    s, vp, cmd, ap_in, ap_mem, gs = lane_arrays(args)
    route, turb_dt = args[1].route, args[1].turb_dt
    wind_mean, turb = args[0].wind_mean, args[0].turb
    per_step = {"derivatives": 4.0, "rk4_sums": 1.0, "wind": 1.0, "guidance": 1.0 / ctrl_every,
                "control": 1.0 / ctrl_every, "monitor": 1.0}  # fmt: skip
    n = 20000
    phases: dict[str, float] = {}
    for code, name in enumerate(PHASES):
        repeat_phase(code, 10, s.copy(), vp, cmd.copy(), ap_in.copy(), ap_mem.copy(),
                     gs.copy(), route, wind_mean, turb, turb_dt, dt_s)  # fmt: skip
        best = float("inf")
        for _ in range(repeat):
            a = (s.copy(), vp, cmd.copy(), ap_in.copy(), ap_mem.copy(), gs.copy())
            t0 = time.process_time()
            repeat_phase(code, n, *a, route, wind_mean, turb, turb_dt, dt_s)
            best = min(best, time.process_time() - t0)
        phases[name] = best / n / LANES * 1e9 * per_step[name]
    phases["rest"] = kernel_ns - sum(phases.values())
    flops = flops_per_run_step(ctrl_every)
    return {"dt_s": dt_s, "lanes": LANES, "ctrl_every": ctrl_every, "steps": steps,
            "kernel_ns_per_run_step": kernel_ns,
            "phases_ns_per_run_step": phases,
            "phases_pct": {k: 100.0 * v / kernel_ns for k, v in phases.items()},
            "flops_per_run_step": flops,
            "gflops_per_core": flops / kernel_ns,
            "pct_of_peak": 100.0 * flops / kernel_ns / PEAK_GFLOPS,
            "pct_of_zen3_peak": 100.0 * flops / kernel_ns / PEAK_ZEN3_GFLOPS,
            "load_average": os.getloadavg()[0]}  # fmt: skip


def wind_copy(samples: tuple[int, ...] = (71221, 87300, 87500, 115152), repeat: int = 7) -> None:
    """CPU ms per call of the block's turbulence copy: the whole series (``loop._wind_lanes``)
    against the time loop's window refilled over the same series (``loop._wind_fill``), for
    series on both sides of glibc's 32 MiB mmap threshold (docs/performance.md 2f)."""
    from engine.core.loop import WIND_WINDOW, _wind_fill, _wind_lanes

    run, mean = np.arange(LANES), np.zeros((LANES, 3))
    for n in samples:
        turb = np.random.default_rng(1).normal(size=(LANES, n, 3))
        _wind_lanes(mean, turb, run, LANES)  # compile or load
        whole, window = [], []
        for _ in range(repeat):
            t0 = time.process_time()
            _wind_lanes(mean, turb, run, LANES)
            whole.append(time.process_time() - t0)
            t0 = time.process_time()
            tb = np.zeros((WIND_WINDOW + 1, 3 * LANES))
            for i0 in range(0, n, WIND_WINDOW):
                _wind_fill(tb, turb, run, i0, LANES)
            window.append(time.process_time() - t0)
        mib = (n + 1) * 3 * LANES * 8 / 2**20
        print(f"{n:7d} samples ({mib:4.1f} MiB): whole copy {1e3 * np.median(whole):6.2f} ms, "
              f"window {1e3 * np.median(window):5.2f} ms (medians of {repeat}), "
              f"load {os.getloadavg()[0]:.2f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--wind-copy", action="store_true", help="time the turbulence copy only")
    args = parser.parse_args()
    if args.wind_copy:
        wind_copy()
        return
    figures = measure(args.dt, args.seconds, args.repeat)
    if args.json:
        print(json.dumps(figures))
        return
    print(f"16-lane block, dt = {figures['dt_s']} s, load {figures['load_average']:.2f}: "
          f"{figures['kernel_ns_per_run_step']:.1f} ns per run-step (CPU time), "
          f"{figures['gflops_per_core']:.2f} GFLOP/s ({figures['pct_of_peak']:.1f} % of peak)")
    for name, ns in figures["phases_ns_per_run_step"].items():  # type: ignore[union-attr]
        print(f"  {name:<12} {ns:8.1f} ns  {figures['phases_pct'][name]:5.1f} %")  # type: ignore[index]


if __name__ == "__main__":
    main()
