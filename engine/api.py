"""Run a mission: validate, seed, allocate, call the kernel, unpack (``simulate``; the engine's
facade, what the app imports, is ``engine/__init__``).

>>> from engine import simulate, MissionSpec, M690A
>>> result = simulate(MissionSpec(np.array([[0.0, 0.0, -10.0]])), M690A)  # doctest: +SKIP
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from engine.core import layout as L
from engine.core.inputs import FlightConfig, flight_config, outputs, run_arrays
from engine.core.loop import LANES, fly
from engine.errors import InvalidParameterError
from engine.gains import gain_table
from engine.mission import MissionSpec
from engine.navigation import flight_route, waypoint_passes
from engine.options import FAST_OPTIONS, FLIGHT_TIME_CAP_S, SimOptions
from engine.results import OUTCOMES, SERIES_COLUMNS, MissionResult, Outcome, result_of
from engine.turbulence import (
    TurbulencePlan,
    draw_streams,
    fill_turbulence,
    noise_need,
    steps_within,
    turbulence_ned,
    turbulence_plan,
)
from engine.vehicle import VehicleParams
from engine.wind import WindSpec

# Re-exported for the engine's own modules (the app imports them from ``engine``).
__all__ = [
    "FAST_OPTIONS",
    "FLIGHT_TIME_CAP_S",
    "LANES",
    "OFFSET_COLUMNS",
    "OUTCOMES",
    "SERIES_COLUMNS",
    "MissionResult",
    "Outcome",
    "RunInputs",
    "SimOptions",
    "WindSpec",
    "check_offset",
    "check_shared",
    "first_horizon_s",
    "nominal_duration_s",
    "prepare_run",
    "result_of",
    "simulate",
    "step_periods",
    "time_limit_s",
    "turbulence_ned",
]

#: Columns of an initial-state offset (``simulate(initial_offset=...)``): position NED (m),
#: velocity NED (m/s), roll, pitch, yaw (rad).
OFFSET_COLUMNS = ("north_m", "east_m", "down_m", "vn_m_s", "ve_m_s", "vd_m_s",
                  "roll_rad", "pitch_rad", "yaw_rad")  # fmt: skip


@dataclass(frozen=True)
class RunInputs:
    """One run's kernel inputs (:func:`prepare_run`; shared by ``simulate`` and
    ``engine.batch.simulate_batch``).

    ``turb`` is the run's turbulence (n, 3), or, from ``prepare_run(draw_turbulence=False)``,
    empty: ``turb_plan`` says how to fill it (``engine.turbulence.fill_turbulence``) and
    ``turb_samples`` how many samples it has (0 without turbulence).
    """

    state0: NDArray[np.float64]
    vp: NDArray[np.float64]
    gains: NDArray[np.float64]
    wind_mean: NDArray[np.float64]
    turb: NDArray[np.float64]
    accel: NDArray[np.float64]
    landing: NDArray[np.float64]
    max_steps: int
    turb_plan: TurbulencePlan | None = None

    @property
    def turb_samples(self) -> int:
        return 0 if self.turb_plan is None else self.turb_plan.n


def step_periods(options: SimOptions) -> tuple[int, int]:
    """Controller and output periods in steps."""
    dt = options.dt_s
    ctrl_every = 1
    if options.controller_rate_hz is not None:
        ctrl_every = max(1, round(1.0 / (options.controller_rate_hz * dt)))
    return ctrl_every, max(1, round(1.0 / (options.output_rate_hz * dt)))


def prepare_run(mission: MissionSpec, route: NDArray[np.float64], vehicle: VehicleParams,
             wind: WindSpec, options: SimOptions, initial_offset: NDArray[np.float64] | None,
             speed_scale: float = 1.0, *, draw_turbulence: bool = True,
             t_max_s: float | None = None) -> RunInputs:  # fmt: skip
    """One run's kernel inputs; ``speed_scale`` multiplies the kernel's route speeds (the
    caller passes the mission and route the run flies, for its time limit and turbulence).

    ``draw_turbulence=False`` leaves ``turb`` empty and only plans it (``turb_plan``): the
    caller fills it where the kernel reads it (``engine.batch``). ``t_max_s``: the run's
    :func:`time_limit_s`, where the caller has it already."""
    t_max = time_limit_s(options, route, vehicle) if t_max_s is None else t_max_s
    state0 = initial_state(route, vehicle)
    if options.initial_yaw_rad is not None:
        state0[L.S_PSI] = options.initial_yaw_rad
    if initial_offset is not None:
        _apply_offset(state0, initial_offset)
    ap = vehicle.autopilot
    gains = gain_table(vehicle)
    plan = turbulence_plan(wind, mission, route, t_max)
    turb = np.zeros((0, 3))
    if plan is not None and draw_turbulence:
        turb = np.empty((plan.n, 3))
        fill_turbulence(plan, draw_streams(plan.seeds, plan.n), turb)
    return RunInputs(
        state0=state0,
        vp=vehicle.to_array(soc0=options.initial_soc,
                            battery_ends_flight=options.battery_ends_flight),
        gains=gains,
        wind_mean=wind.mean_ned_m_s(),
        turb=turb,
        accel=np.array([ap.max_accel_m_s2, ap.max_vertical_accel_m_s2,
                        ap.max_angular_accel_rad_s2, ap.max_yaw_accel_rad_s2]),
        landing=np.array([ap.land_slow_below_m, ap.land_speed_m_s, speed_scale,
                          *track_scaler(mission, route, vehicle, gains)]),
        max_steps=math.ceil(t_max / options.dt_s),
        turb_plan=plan,
    )


def track_scaler(mission: MissionSpec, route: NDArray[np.float64], vehicle: VehicleParams,
                 gains: NDArray[np.float64]) -> tuple[float, float, float]:
    """The kernel's track scaler inputs (``engine.core.inputs.RunArrays.landing[3:6]``): its
    position gain, its time constant (s) and the acceleration feed-forward flag
    (``autopilot.accel_feedforward``); all zero
    but on the route of a planned ArduCopter 4.x S-curve (``navigation = "arducopter"``, not a
    log's timed track), whose reference waits for a vehicle that lags as the firmware's does
    (``AC_WPNav::advance_wp_target_along_track``, Copter 4.1+).

    The gain is ``autopilot.pos_xy_p`` (PSC_POSXY_P) where set, else the kernel's own
    position gain (the ``C_X`` kp of ``gains``, the run's gain table): the track error the
    scaler reads is the one the kernel's position loop leaves, so its gain is the one the
    firmware's formula pairs it with. The time constant is WPNAV_ACCEL / WPNAV_JERK (2.5 s
    at the defaults).
    """
    ap = vehicle.autopilot
    if ap.navigation != "arducopter" or mission.times_s is not None or math.isnan(route[0, L.R_T]):
        return 0.0, 0.0, 0.0
    kp = ap.pos_xy_p if ap.pos_xy_p is not None else float(gains[L.C_X, L.G_KP])
    return kp, ap.max_accel_m_s2 / ap.wp_jerk_m_s3, 1.0 if ap.accel_feedforward else 0.0


def _apply_offset(state0: NDArray[np.float64], offset: NDArray[np.float64]) -> None:
    """Add an :data:`OFFSET_COLUMNS` offset; the NED velocity goes into the body frame."""
    off = check_offset(offset)
    state0[L.S_X : L.S_Z + 1] += off[0:3]
    state0[L.S_PHI : L.S_PSI + 1] += off[6:9]
    phi, theta, psi = state0[L.S_PHI], state0[L.S_THETA], state0[L.S_PSI]
    cf, sf, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    # Rows of R^T (NED -> body) for the 3-2-1 Euler angles.
    r_nb = np.array([
        [ct * cp, ct * sp, -st],
        [sf * st * cp - cf * sp, sf * st * sp + cf * cp, sf * ct],
        [cf * st * cp + sf * sp, cf * st * sp - sf * cp, cf * ct],
    ])  # fmt: skip
    state0[L.S_U : L.S_W + 1] += r_nb @ off[3:6]


def simulate(mission: MissionSpec, vehicle: VehicleParams, wind: WindSpec | None = None,
             options: SimOptions | None = None, *,
             initial_offset: NDArray[np.float64] | None = None,
             shared: NDArray[np.float64] | None = None) -> MissionResult:  # fmt: skip
    """Fly ``mission`` with ``vehicle`` in ``wind`` and report energy, battery and trajectory.

    Battery depletion, divergence and the time limit are outcomes in the result, not errors;
    invalid input raises :class:`engine.errors.InvalidParameterError`.

    The turbulence is drawn and filtered for a first horizon (:func:`first_horizon_s`), not
    the whole time limit; a flight that outlives it is flown again with all of it. The
    result is the same either way, bit for bit (``tests/engine/test_horizon.py``).

    Parameters
    ----------
    initial_offset : array of 9 floats, optional
        Added to the initial state (:data:`OFFSET_COLUMNS`): a Monte-Carlo run replayed alone.
    shared : ndarray(float64), shape (>= 2,), optional
        Progress and cancel, readable and writable while the kernel runs (for instance a
        view of shared memory): the kernel writes its simulated time (s) into ``shared[1]``
        every 1024 steps, and stops with the outcome ``cancelled`` once ``shared[0]`` is set.
        A flight flown again (above) starts its time from 0 again.
    """
    wind = wind or WindSpec()
    options = options or SimOptions()
    route = flight_route(mission, vehicle)
    nominal = nominal_duration_s(route, vehicle)
    t_max = time_limit_s(options, route, vehicle, nominal)
    run = prepare_run(mission, route, vehicle, wind, options, initial_offset,
                      draw_turbulence=False, t_max_s=t_max)  # fmt: skip
    ctrl_every, out_every = step_periods(options)
    if shared is None:
        shared = np.zeros(2)
    check_shared(shared, 2)
    flight = flight_config(route, mission.lookahead_m, mission.waypoint_radius_m,
                           wind.turbulence_dt_s, options.dt_s, ctrl_every, out_every)  # fmt: skip
    plan, steps = run.turb_plan, run.max_steps
    turb = np.zeros((0, 3))
    if plan is not None:
        # The noise and the filter for the first horizon only; a flight that reaches the
        # step whose turbulence lies past it is flown again with all of it (bit for bit the
        # same result either way: ``turbulence.steps_within``).
        need = noise_need(wind, first_horizon_s(nominal, t_max))
        n = plan.n if need is None else min(plan.n, need.n)
        if n < plan.n:
            steps = min(steps, steps_within(n, wind.turbulence_dt_s, options.dt_s))
        turb = _turbulence(plan, n)
    summary, out = _fly_one(run, turb, steps, flight, shared, out_every)
    if steps < run.max_steps and summary[L.Y_STEPS] >= steps:
        assert plan is not None
        summary, out = _fly_one(run, _turbulence(plan, plan.n), run.max_steps, flight, shared,
                                out_every)  # fmt: skip
    n_out = int(summary[L.Y_N_OUT])
    # A view of the output while it fills most of it; a copy that frees the rest otherwise.
    series = out[:n_out] if 2 * n_out >= out.shape[0] else out[:n_out].copy()
    result = result_of(summary, series, route, vehicle, options)
    if mission.times_s is not None:  # a timed route's points are samples, not waypoints
        return result
    return replace(result, waypoints=tuple(waypoint_passes(series, mission)))


#: The first horizon of a single run's turbulence (:func:`first_horizon_s`): this multiple of
#: the nominal flight time plus :data:`FIRST_HORIZON_MARGIN_S`. An estimate, not a bound: the
#: nominal flight ignores wind and turns, and most flights end within several per cent of it
#: (the long survey flies 1162.7 s, 6.5 % over its 1091.5 s nominal: a first horizon of 1424 s
#: against a 2303 s time limit); a flight in a strong head wind, or
#: one that times out, outlives it and is flown again with all of its turbulence (its time
#: limit's: twice the nominal plus two minutes, :func:`time_limit_s`).
FIRST_HORIZON_FACTOR = 1.25
#: Seconds added to the first horizon (:data:`FIRST_HORIZON_FACTOR`); an estimate.
FIRST_HORIZON_MARGIN_S = 60.0


def first_horizon_s(nominal_s: float, t_max_s: float) -> float:
    """How long a single run's first flight draws and filters turbulence for (s), at most its
    time limit ``t_max_s`` (:data:`FIRST_HORIZON_FACTOR`)."""
    return min(t_max_s, nominal_s * FIRST_HORIZON_FACTOR + FIRST_HORIZON_MARGIN_S)


def _turbulence(plan: TurbulencePlan, n: int) -> NDArray[np.float64]:
    """The first ``n`` samples of ``plan``'s turbulence (n, 3), drawn and filtered."""
    turb = np.empty((n, 3))
    fill_turbulence(replace(plan, n=n), draw_streams(plan.seeds, n), turb)
    return turb


def _fly_one(run: RunInputs, turb: NDArray[np.float64], max_steps: int, flight: FlightConfig,
             shared: NDArray[np.float64], out_every: int,
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:  # fmt: skip
    """Fly ``run`` alone with the turbulence ``turb``, at most ``max_steps`` steps: its
    summary row and its output (rows for ``max_steps``)."""
    out = np.empty((1, max_steps // out_every + 2, L.NOUT))
    summary = np.zeros((1, L.NY))
    fly(run_arrays(run.state0[None], run.vp[None], run.gains[None], run.wind_mean[None],
                   turb[None], run.state0[None, L.S_PSI], run.accel[None], run.landing[None],
                   np.array([max_steps])),
        flight, outputs(out, summary, shared, 1), 0)  # fmt: skip
    return summary[0], out[0]


def check_shared(shared: NDArray[np.float64], size: int) -> None:
    if shared.dtype != np.float64 or shared.ndim != 1 or shared.shape[0] < size:
        raise InvalidParameterError("shared", f"needs a float64 array of at least {size} values")


def time_limit_s(options: SimOptions, route: NDArray[np.float64], vehicle: VehicleParams,
                 nominal_s: float | None = None) -> float:  # fmt: skip
    """A run's time limit (s): ``options.max_flight_time_s``, else twice the nominal flight
    (``nominal_s``, default :func:`nominal_duration_s`) plus two minutes, at most
    :data:`FLIGHT_TIME_CAP_S`."""
    if options.max_flight_time_s:
        return options.max_flight_time_s
    nominal = nominal_duration_s(route, vehicle) if nominal_s is None else nominal_s
    return min(nominal * 2.0 + 120.0, FLIGHT_TIME_CAP_S)


def check_offset(offset: NDArray[np.float64]) -> NDArray[np.float64]:
    """An :data:`OFFSET_COLUMNS` offset as float64, or :class:`InvalidParameterError`."""
    off = np.asarray(offset, dtype=np.float64)
    if off.shape != (len(OFFSET_COLUMNS),) or not np.all(np.isfinite(off)):
        raise InvalidParameterError(
            "initial_offset", f"needs {len(OFFSET_COLUMNS)} finite values {OFFSET_COLUMNS}"
        )
    return off


def nominal_duration_s(route: NDArray[np.float64], vehicle: VehicleParams) -> float:
    """Route time (s) at the leg speeds and vertical limits, with holds, ignoring wind; a
    timed route's last time."""
    if not math.isnan(route[0, L.R_T]):
        return float(route[-1, L.R_T])
    ap = vehicle.autopilot
    total = float(route[:, L.R_HOLD].sum())
    for k in range(1, route.shape[0]):
        d = route[k, :3] - route[k - 1, :3]
        horizontal = math.hypot(d[0], d[1]) / route[k, L.R_SPEED]
        vertical = abs(d[2]) / (ap.max_climb_m_s if d[2] < 0 else ap.max_descent_m_s)
        total += max(horizontal, vertical)
    return total


def initial_state(route: NDArray[np.float64], vehicle: VehicleParams) -> NDArray[np.float64]:
    """At rest at the route's start, rotors at hover speed, facing the first horizontal leg."""
    s = np.zeros(L.NX)
    s[L.S_X : L.S_Z + 1] = route[0, :3]
    s[L.S_OMEGA : L.S_OMEGA + 4] = vehicle.hover_rotor_speed_rad_s()
    for k in range(1, route.shape[0]):
        dx, dy = route[k, 0] - route[0, 0], route[k, 1] - route[0, 1]
        if math.hypot(dx, dy) > 1e-6:
            s[L.S_PSI] = math.atan2(dy, dx)
            break
    return s
