"""The flight kernel's bundled inputs (``engine.core.inputs``), its phase timers, and the long
survey's energy pinned to 9 digits across kernel speed-ups (issue 15)."""

from __future__ import annotations

import numpy as np
import pytest

from engine.api import FAST_OPTIONS, SimOptions, simulate
from engine.core import layout as L
from engine.core.inputs import FlightConfig, flight_config, outputs, run_arrays
from engine.core.loop import LANES, fly
from engine.core.profile import (
    CHAIN_NONE,
    CHAIN_STAGES,
    CHAIN_STEPS,
    PHASES,
    repeat_phase,
    rk4_chain,
)
from engine.presets import M690A
from engine.reference import LONG_SURVEY, SHORT_TRIANGLE

#: The long survey's energy at dt = 1 ms on main before issue 15's kernel work (f59db48,
#: 537063.0761808679 J, measured); kernel speed-ups keep it to 9 significant digits (with the
#: explicit fma of engine.core.fastmath on an FMA CPU: 537063.0761808676 J, measured).
LONG_SURVEY_ENERGY_J = 537063.0762


@pytest.mark.slow
def test_long_survey_energy_unchanged_to_nine_digits() -> None:
    run = simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, SimOptions())
    assert run.outcome == "completed"
    assert f"{run.energy_j:.9g}" == f"{LONG_SURVEY_ENERGY_J:.9g}"


def test_flight_config_fixes_the_number_types() -> None:
    """Ints where floats belong would compile a second kernel; the builder converts them."""
    cfg = flight_config(np.zeros((2, L.NR)), 3, 2, 0.02, 0.01, 1.0, 10.0)
    assert isinstance(cfg, FlightConfig)
    assert [type(v) for v in cfg[1:]] == [float, float, float, float, int, int]
    assert cfg.route.flags.c_contiguous and cfg.route.dtype == np.float64


def test_one_compiled_single_run_kernel_serves_every_caller() -> None:
    before = len(fly.signatures)
    for options in (FAST_OPTIONS, SimOptions(dt_s=0.005, controller_rate_hz=None)):
        simulate(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, options)
    assert len(fly.signatures) == max(before, 1)


def test_bundled_call_equals_simulate() -> None:
    """The kernel called with the bundles by hand flies the run ``simulate`` flies."""
    from engine.api import prepare_run, step_periods
    from engine.navigation import flight_route

    mission, wind = SHORT_TRIANGLE.mission, SHORT_TRIANGLE.wind
    route = flight_route(mission, M690A)
    run = prepare_run(mission, route, M690A, wind, FAST_OPTIONS, None)
    ctrl_every, out_every = step_periods(FAST_OPTIONS)
    out = np.empty((1, run.max_steps // out_every + 2, L.NOUT))
    summary, shared = np.zeros((1, L.NY)), np.zeros(2)
    fly(run_arrays(run.state0[None], run.vp[None], run.gains[None], run.wind_mean[None],
                   run.turb[None], run.state0[None, L.S_PSI], run.accel[None], run.landing[None],
                   np.array([run.max_steps])),
        flight_config(route, mission.lookahead_m, mission.waypoint_radius_m,
                      wind.turbulence_dt_s, FAST_OPTIONS.dt_s, ctrl_every, out_every),
        outputs(out, summary, shared, 1), 0)  # fmt: skip
    alone = simulate(mission, M690A, wind, FAST_OPTIONS)
    assert summary[0, L.Y_ENERGY] == alone.energy_j
    assert shared[1] == alone.flight_time_s


def test_vehicle_reciprocals_are_exact() -> None:
    vp = M690A.to_array()
    assert vp.shape == (L.NV,)
    assert vp[L.V_INV_MASS] == 1.0 / M690A.mass_kg
    assert vp[L.V_INV_TE] == 1.0 / M690A.motor_time_constant_s
    assert vp[L.V_INV_KT] == 1.0 / M690A.motor_torque_constant_n_m_a


def test_the_rk4_chain_timer_takes_rk4_steps() -> None:
    """``rk4_chain`` (bench_rk4_chain.py) takes the kernel's RK4 step: its checksum after one
    step from rest in a wind (``s[0]`` plus the last stage input's x) is that of the same
    step computed here from ``derivatives``; chained steps differ from repeated first ones."""
    from tests.engine.helpers import hover_state, rates

    s0 = hover_state(M690A)
    vp = M690A.to_array()
    cmd = np.concatenate([s0[L.S_OMEGA : L.S_OMEGA + 4] * 1.01, [3.0, 2.0, 0.0]])
    dt = 0.001

    def f(state: np.ndarray) -> np.ndarray:
        return rates(M690A, state, cmd[:4], (3.0, 2.0, 0.0))[0]

    k1 = f(s0)
    k2 = f(s0 + 0.5 * dt * k1)
    k3 = f(s0 + 0.5 * dt * k2)
    k4 = f(s0 + dt * k3)
    s1 = s0 + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    assert rk4_chain(s0, vp, cmd, 1, dt, CHAIN_STEPS) == s1[0] + (s0 + dt * k3)[0]
    assert rk4_chain(s0, vp, cmd, 1, dt, CHAIN_STAGES) == s0[0] + s1[0]
    steps, stages = (rk4_chain(s0, vp, cmd, 50, dt, m) for m in (CHAIN_STEPS, CHAIN_STAGES))
    assert steps != stages and np.isfinite(rk4_chain(s0, vp, cmd, 50, dt, CHAIN_NONE))


def test_every_phase_timer_runs_and_does_work() -> None:
    """The profile's phase timers (bench_kernel_phases.py) run each phase on a block."""
    W = LANES
    s = np.zeros(L.NX * W)
    s[L.S_OMEGA * W : (L.S_OMEGA + 4) * W] = M690A.hover_rotor_speed_rad_s()
    vp = np.repeat(M690A.to_array(), W)
    cmd = np.zeros(7 * W)
    cmd[: 4 * W] = M690A.hover_rotor_speed_rad_s()
    from engine.core import autopilot as AP
    from engine.core.guidance import NGS

    route = np.zeros((3, L.NR))
    route[:, L.R_T] = np.nan
    route[1:, L.R_Z], route[1:, L.R_SPEED] = -10.0, 5.0
    gs = np.zeros((W, NGS))
    gs[:, 0], gs[:, 1] = 1.0, -1.0
    turb = np.zeros((W, 4, 3))
    sums = []
    for code in range(len(PHASES)):
        sums.append(repeat_phase(code, 3, s.copy(), vp, cmd.copy(), np.zeros(AP.NP * W),
                                 np.zeros(AP.NMEM * W), gs.copy(), route, np.zeros((W, 3)),
                                 turb, 0.02, 0.001))  # fmt: skip
    assert all(np.isfinite(sums))
    # control's checksum: three rotor speed commands, each within the motor's range.
    lo, hi = vp[L.V_OMEGA_MIN * W], vp[L.V_OMEGA_MAX * W]
    assert 3 * lo <= sums[PHASES.index("control")] <= 3 * hi
    assert sums[PHASES.index("control")] > 0.0
