"""ArduCopter 4.x as flown (issue 17): the track scaler that makes the S-curve reference wait
for a vehicle that lags, and the S-curve's acceleration feed-forward (engine.core.guidance
``reference_clock`` / ``guide_timed``, engine.core.autopilot ``pid_ff``)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from engine.api import SimOptions, simulate
from engine.core import autopilot as AP
from engine.core import layout as L
from engine.core.guidance import G_HOLD, G_LEG, G_SCALE, G_TAU, NGS, guide_timed
from engine.errors import InvalidParameterError
from engine.gains import gain_table
from engine.mission import MissionSpec
from engine.nav_legs import SAMPLE_S
from engine.navigation import plan_arducopter
from engine.presets import M690A
from engine.vehicle import AutopilotParams, VehicleParams
from engine.wind import WindSpec


def _vehicle(**changes: object) -> VehicleParams:
    return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                **changes))  # fmt: skip


def _kernel_gain(vehicle: VehicleParams) -> float:
    return float(gain_table(vehicle)[L.C_X, L.G_KP])


#: A 150 m straight leg north at 10 m altitude, flown from a hover (no take-off, no landing).
LEG = MissionSpec(np.array([[0, 0, -10.0], [150, 0, -10]]), takeoff=False,
                  return_to_start=False, land=False)  # fmt: skip


def _straight_route(speed: float, duration: float) -> np.ndarray:
    """A timed route north at constant ``speed`` sampled every SAMPLE_S (kernel columns)."""
    t = np.arange(0.0, duration + 1e-9, SAMPLE_S)
    route = np.zeros((t.size, L.NR))
    route[:, L.R_X], route[:, L.R_SPEED], route[:, L.R_KIND], route[:, L.R_T] = (
        speed * t, speed, 1.0, t)  # fmt: skip
    return route


def _clock_run(route: np.ndarray, kp: float, vehicle_speed: float | None,
               t_end: float) -> tuple[np.ndarray, float, float]:  # fmt: skip
    """Drive the kernel's guide_timed at 100 Hz with a vehicle moving north at
    ``vehicle_speed`` (None: sitting on the setpoint it was given). Returns the reference
    times, the last along-track error and the last filtered scale."""
    ap_in = np.zeros(AP.NP)
    ap_in[AP.P_TRACK], ap_in[AP.P_TRACK + 1], ap_in[AP.P_TRACK + 2] = kp, 2.5, 1.0
    gs = np.zeros(NGS)
    gs[G_LEG], gs[G_HOLD] = 1.0, -1.0
    x, err, taus, dt = 0.0, 0.0, [], 0.01
    for n in range(round(t_end / dt)):
        t = n * dt
        # None: exactly where the last setpoint was.
        x = ap_in[AP.P_TARGET] if vehicle_speed is None else vehicle_speed * t
        err = ap_in[AP.P_TARGET] - x  # the error the scaler reads: to the last setpoint
        guide_timed(route, gs, t, x, 0.0, 0.0, 2.0, ap_in, 0, 1)
        taus.append(gs[G_TAU])
    return np.array(taus), float(err), float(gs[G_SCALE])


def test_reference_clock_settles_at_the_firmwares_equilibrium() -> None:
    """ArduCopter's scaler clamp(0.05 + (v - kP e) / |v_t|, 0, 1): a vehicle held to 2 m/s
    on a 5 m/s reference makes it advance at 2/5 of the clock with the error at
    0.05 |v_t| / kP; one sitting on its setpoint leaves the clock alone."""
    route = _straight_route(5.0, 200.0)
    kp = 0.64
    taus, err, scale = _clock_run(route, kp, 2.0, 120.0)
    assert scale == pytest.approx(2.0 / 5.0, abs=1e-3)
    assert err == pytest.approx(0.05 * 5.0 / kp, rel=0.02)
    assert (taus[-1] - taus[-1001]) / 10.0 == pytest.approx(0.4, abs=2e-3)
    taus, err, scale = _clock_run(route, kp, None, 60.0)
    assert scale == 1.0
    assert taus[-1] == pytest.approx(0.01 * (taus.size - 1), abs=1e-9)
    # Without the scaler gain the reference runs on the clock whatever the vehicle does.
    taus, err, scale = _clock_run(route, 0.0, 2.0, 60.0)
    assert err > 100.0


def test_a_vehicle_that_cannot_keep_up_makes_the_reference_wait() -> None:
    """In a 12 m/s headwind the M690A at its 15° tilt limit makes about 2.5 m/s over the
    ground on a 5 m/s leg: the reference waits, the along-track error stays near
    0.05 |v| / kP instead of growing to tens of metres, and the flight takes longer."""
    wind = WindSpec(speed_m_s=12.0, from_azimuth_rad=0.0)
    opts = SimOptions(dt_s=0.005)
    plan = plan_arducopter(LEG, _vehicle())
    bound = 0.05 * 5.0 / _kernel_gain(_vehicle())  # 0.39 m with the kernel's gain 0.64
    errors = {}
    for p in (None, 0.0):
        r = simulate(LEG, _vehicle(pos_xy_p=p), wind, options=opts)
        assert r.outcome == "completed"
        x, leg = r.column("x_m"), r.column("leg").astype(int)
        cruise = (x > 40.0) & (x < 110.0)
        # The setpoint lies between route rows leg - 1 and leg: ahead of the vehicle by at
        # most route[leg] - x (one sample, 0.5 m at 5 m/s, above the true error).
        errors[p] = float((plan.route[leg, 0] - x)[cruise].max())
        assert r.flight_time_s > plan.duration_s + 25.0
    assert errors[None] <= bound + 5.0 * SAMPLE_S + 0.1
    assert errors[0.0] > 20.0  # on the clock the reference runs away


def test_a_vehicle_that_keeps_up_flies_the_plans_time() -> None:
    """Without wind the M690A keeps up with a 5 m/s S-curve leg: the flight lasts the plan's
    time within about a second (the scaler holds the reference back a little where the
    target speed is small, at the start and the end of the leg), and on the clock exactly."""
    opts = SimOptions(dt_s=0.005)
    plan = plan_arducopter(LEG, _vehicle())
    r = simulate(LEG, _vehicle(), options=opts)
    assert r.outcome == "completed"
    assert plan.duration_s <= r.flight_time_s <= plan.duration_s + 1.5
    clock = simulate(LEG, _vehicle(pos_xy_p=0.0), options=opts)
    assert clock.flight_time_s == pytest.approx(plan.duration_s, abs=0.05)


def test_acceleration_feed_forward_stops_at_the_waypoint() -> None:
    """The mission of test_a_delay_stops_at_the_waypoint_and_the_kernel_follows: with the
    S-curve's acceleration fed forward the kernel stops within 0.3 m of the waypoint
    (measured 0.15 m, with or without the scaler); with velocity feed-forward only, on the
    clock (the engine before), it overshoots by over a metre (1.16 m, peak 5.92 m/s on a
    5 m/s leg)."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]]),
                          hold_s=np.array([0.0, 6.0, 0.0]), return_to_start=False,
                          land=False)  # fmt: skip
    out = {}
    for name, changes in (("default", {}), ("clock", {"pos_xy_p": 0.0}),
                          ("before", {"pos_xy_p": 0.0, "accel_feedforward": False})):  # fmt: skip
        r = simulate(mission, _vehicle(**changes), options=SimOptions(dt_s=0.002))
        t, x, y = r.column("time_s"), r.column("x_m"), r.column("y_m")
        first = (t > 5.0) & (t < 30.0) & (np.abs(y) < 1.0)
        ground = np.hypot(r.column("vn_m_s"), r.column("ve_m_s"))
        out[name] = (float(x[first].max() - 40.0), float(ground[first].max()))
    for name in ("default", "clock"):
        assert out[name][0] < 0.3 and out[name][1] < 5.1
    assert out["before"][0] > 0.8 and out["before"][1] > 5.5


def test_log_replays_and_other_models_ignore_the_scaler() -> None:
    """A timed mission (a log's track) flies the same numbers whatever the navigation model;
    the run inputs carry no track scaler but for a planned S-curve."""
    from engine.api import track_scaler
    from engine.navigation import flight_route

    timed = MissionSpec(np.array([[0, 0, -10.0], [30, 5, -12], [60, -5, -12], [60, 20, 0.0]]),
                        times_s=np.array([6.0, 14.0, 22.0, 30.0]), return_to_start=False,
                        land=True)  # fmt: skip
    opts = SimOptions(dt_s=0.005)
    a = simulate(timed, _vehicle(), options=opts)
    b = simulate(timed, M690A, options=opts)
    assert np.array_equal(a.series, b.series)
    assert track_scaler(timed, flight_route(timed, _vehicle()), _vehicle(),
                        gain_table(_vehicle())) == (0.0, 0.0, 0.0)  # fmt: skip
    for nav in ("lookahead", "arducopter_legacy", "px4"):
        v = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=nav))
        assert track_scaler(LEG, flight_route(LEG, v), v, gain_table(v)) == (0.0, 0.0, 0.0)
    v = _vehicle(wp_jerk_m_s3=2.0)
    kp, tc, ff = track_scaler(LEG, flight_route(LEG, v), v, gain_table(v))
    assert (kp, tc, ff) == (_kernel_gain(v), 2.5 / 2.0, 1.0)  # WPNAV_ACCEL / WPNAV_JERK
    v = _vehicle(pos_xy_p=1.0, accel_feedforward=False)
    assert track_scaler(LEG, flight_route(LEG, v), v, gain_table(v))[::2] == (1.0, 0.0)


def test_scaled_lanes_equal_runs_flown_alone() -> None:
    """Each lane of a block keeps its own reference clock: a batch of S-curve runs in winds
    from calm to a headwind they cannot keep up with gives the numbers of each run alone."""
    from engine.batch import simulate_batch
    from engine.core.loop import LANES

    vehicles = [_vehicle().with_changes(mass_kg=M690A.mass_kg * (1.0 + 0.01 * i))
                for i in range(LANES)]  # fmt: skip
    winds = [WindSpec(speed_m_s=0.8 * i) for i in range(LANES)]
    opts = SimOptions(dt_s=0.01)
    batch = simulate_batch(LEG, vehicles, winds, opts, threads=1)
    times = []
    for i in (0, LANES - 1):
        alone = simulate(LEG, vehicles[i], winds[i], opts)
        assert batch.result(i).energy_j == alone.energy_j
        np.testing.assert_array_equal(batch.result(i).series, alone.series)
        times.append(alone.flight_time_s)
    assert times[1] > times[0] + 10.0  # the 12 m/s headwind lane waited


@pytest.mark.parametrize(("changes", "field"), [
    ({"pos_xy_p": -1.0}, "autopilot.pos_xy_p"),
    ({"pos_xy_p": math.inf}, "autopilot.pos_xy_p"),
    ({"accel_feedforward": "yes"}, "autopilot.accel_feedforward"),
])  # fmt: skip
def test_bad_track_scaler_settings_name_the_field(changes: dict[str, object],
                                                  field: str) -> None:  # fmt: skip
    with pytest.raises(InvalidParameterError) as err:
        AutopilotParams(**changes)  # type: ignore[arg-type]
    assert err.value.field == field


def test_the_scaler_filter_is_the_firmwares_first_order_update() -> None:
    """``_track_scalar_dt += (scaler - _track_scalar_dt) * dt / tc`` with tc = WPNAV_ACCEL /
    WPNAV_JERK (AC_WPNav ``track_scaler_tc = 0.01 * get_wp_acceleration() / _wp_jerk``): with
    the instantaneous scaler held at 0 (a vehicle standing far behind) the filtered scale is
    ``(1 - dt/tc)^n`` after n steps, and back at 1 (a vehicle far ahead) it is
    ``1 - (1 - s0) (1 - dt/tc)^n``; the reference time advances by the filtered scale."""
    from engine.api import track_scaler
    from engine.navigation import flight_route

    v = _vehicle(wp_jerk_m_s3=2.0)  # tc = 2.5 / 2 = 1.25 s
    kp, tc, ff = track_scaler(LEG, flight_route(LEG, v), v, gain_table(v))
    route = _straight_route(5.0, 200.0)
    ap_in = np.zeros(AP.NP)
    ap_in[AP.P_TRACK], ap_in[AP.P_TRACK + 1], ap_in[AP.P_TRACK + 2] = kp, tc, ff
    gs = np.zeros(NGS)
    gs[G_LEG], gs[G_HOLD] = 1.0, -1.0
    dt, n1, n2 = 0.01, 300, 200
    scales, taus = [], []
    for n in range(n1 + n2 + 1):
        x = -500.0 if n <= n1 else 1000.0  # behind: scaler 0; ahead: scaler 1 (clamped)
        guide_timed(route, gs, n * dt, x, 0.0, 0.0, 2.0, ap_in, 0, 1)
        scales.append(gs[G_SCALE])
        taus.append(gs[G_TAU])
    s, tau = np.array(scales), np.array(taus)
    q = 1.0 - dt / tc
    # The reference starts from rest (no target velocity at its first step, scaler 1), so
    # the filter starts from 1 at the second step.
    down = q ** np.arange(n1)
    np.testing.assert_allclose(s[1 : n1 + 1], down, rtol=1e-12, atol=1e-15)
    # n1 - 1 steps at the time constant's rate: e^(-t / tc) in the continuous limit.
    assert s[n1] == pytest.approx(math.exp(-(n1 - 1) * dt / tc), rel=0.01)
    up = 1.0 - (1.0 - down[-1]) * q ** np.arange(1, n2 + 1)
    np.testing.assert_allclose(s[n1 + 1 :], up, rtol=1e-12)
    np.testing.assert_allclose(np.diff(tau), s[1:] * dt, rtol=1e-9, atol=1e-15)


#: A 40 m leg north with a 6 s delay at its end, then 40 m east (no take-off or landing).
STOP = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]]),
                   hold_s=np.array([0.0, 6.0, 0.0]), takeoff=False, return_to_start=False,
                   land=False)  # fmt: skip


def _lagging_run(mission: MissionSpec, kp: float, speed: float, t_end: float,
                 radius: float = 2.0) -> dict[str, np.ndarray]:  # fmt: skip
    """Drive guide_timed at 100 Hz on the mission's S-curve reference with a vehicle that
    flies straight at its last setpoint at most ``speed`` m/s (a slow vehicle), the scaler
    at gain ``kp``. Returns the clock, reference time, wait flag and vehicle position."""
    from engine.core.guidance import G_WAIT

    route = plan_arducopter(mission, _vehicle()).route
    ap_in = np.zeros(AP.NP)
    ap_in[AP.P_TRACK], ap_in[AP.P_TRACK + 1], ap_in[AP.P_TRACK + 2] = kp, 2.5, 1.0
    gs = np.zeros(NGS)
    gs[G_LEG], gs[G_HOLD] = 1.0, -1.0
    p, dt = route[0, :3].copy(), 0.01
    out: dict[str, list[object]] = {"t": [], "tau": [], "wait": [], "pos": []}
    for n in range(round(t_end / dt)):
        if n:
            d = ap_in[AP.P_TARGET : AP.P_TARGET + 3] - p
            dist = float(np.linalg.norm(d))
            if dist > 0.0:
                p = p + d / dist * min(speed * dt, dist)
        guide_timed(route, gs, n * dt, p[0], p[1], p[2], radius, ap_in, 0, 1)
        for key, value in (("t", n * dt), ("tau", gs[G_TAU]), ("wait", gs[G_WAIT]),
                           ("pos", p.copy())):  # fmt: skip
            out[key].append(value)
    return {key: np.array(value) for key, value in out.items()} | {"route": route}


def test_a_stops_delay_starts_once_the_vehicle_is_within_the_radius() -> None:
    """AC_WPNav: a waypoint that is not a fast waypoint is reached once the S-curve finished
    and the vehicle is within WPNAV_RADIUS; only then does the delay's timer start. A vehicle
    held to 1 m/s with a weak scaler gain (0.02) arrives metres behind the reference: the
    reference time stops at the arrival while the vehicle is outside the radius, for
    (distance - radius) / speed, and then the delay runs in full, so the reference leaves
    the stop that much later than the plan's delay says."""
    run = _lagging_run(STOP, 0.02, 1.0, 90.0)
    route, t, tau, wait = run["route"], run["t"], run["tau"], run["wait"]
    dist = np.linalg.norm(run["pos"] - np.array([40.0, 0.0, -10.0]), axis=1)
    rest = np.flatnonzero(np.all(route[1:, :3] == route[:-1, :3], axis=1)) + 1
    arrival, last = route[rest[0] - 1, L.R_T], route[rest[-1], L.R_T]  # the delay's rows
    waiting = np.flatnonzero(wait != 0.0)
    assert waiting.size and np.all(np.diff(waiting) == 1)  # one wait, at the stop
    i0, i1 = waiting[0], waiting[-1]
    assert np.all(tau[i0 : i1 + 1] == arrival)  # the reference's time stands still
    assert np.all(dist[i0 : i1 + 1] > 2.0) and dist[i1 + 1] <= 2.0
    # The vehicle flies straight in at 1 m/s: the wait is the time to enter the radius.
    wait_s = t[i1 + 1] - t[i0]
    assert wait_s == pytest.approx((dist[i0] - 2.0) / 1.0, abs=0.02)
    assert wait_s > 3.0
    # Then the delay runs on the clock: the reference leaves the stop a full delay later.
    leave = t[np.flatnonzero(tau > last)[0]]
    assert leave - t[i1 + 1] == pytest.approx(last - arrival, abs=0.02)
    assert leave - t[i0] == pytest.approx(wait_s + last - arrival, abs=0.03)


def test_a_fast_waypoint_does_not_wait_for_the_radius() -> None:
    """The same slow vehicle through the same corner without a delay (a fast waypoint: "fast
    waypoints are complete once the intermediate point reaches the destination"): the
    reference passes the waypoint with the vehicle metres outside the radius, never waits."""
    fast = replace(STOP, hold_s=None)
    plan = plan_arducopter(fast, _vehicle())
    run = _lagging_run(fast, 0.02, 1.0, 90.0)
    dist = np.linalg.norm(run["pos"] - np.array([40.0, 0.0, -10.0]), axis=1)
    assert not np.any(run["wait"])
    passed = np.flatnonzero(run["tau"] >= plan.waypoint_times_s[1])[0]
    assert dist[passed] > 4.0
    assert np.all(np.diff(run["tau"]) > 0.0)


def test_a_sluggish_vehicle_starts_the_delay_inside_the_radius() -> None:
    """Through the kernel: the M690A with slow rate loops (2 rad/s) overshoots an S-curve
    stop by over 3 m; the reference waits at the stop until the vehicle is back within
    WPNAV_RADIUS and then holds for the whole delay, so it leaves the stop later than the
    plan's delay after its arrival. The route's ``leg`` column is the reference's row."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [60, 0, -10], [60, 30, -10]]),
                          hold_s=np.array([0.0, 6.0, 0.0]), takeoff=False,
                          return_to_start=False, land=False)  # fmt: skip
    v = _vehicle(rate_bandwidth_rad_s=2.0)
    route = plan_arducopter(mission, v).route
    rest = np.flatnonzero(np.all(route[1:, :3] == route[:-1, :3], axis=1)) + 1
    arrival, last = rest[0] - 1, rest[-1]
    delay = route[last, L.R_T] - route[arrival, L.R_T]
    r = simulate(mission, v, options=SimOptions(dt_s=0.005))
    assert r.outcome == "completed"
    t, leg = r.column("time_s"), r.column("leg").astype(int)
    xyz = np.column_stack([r.column("x_m"), r.column("y_m"), r.column("z_m")])
    dist = np.linalg.norm(xyz - np.array([60.0, 0.0, -10.0]), axis=1)
    i_arr = np.flatnonzero(leg > arrival)[0]  # the S-curve finished at the stop
    back = np.flatnonzero(dist[i_arr:] <= 2.0)
    assert back.size  # it comes back within the radius before it leaves
    i_in = i_arr + back[0]
    t_leave = t[np.flatnonzero(leg > last)[0]]
    assert dist[i_arr] > 2.0
    assert t[i_in] - t[i_arr] > 2.0  # it took the vehicle seconds to come back in
    step = t[1] - t[0]  # the series' output step
    assert t_leave - t[i_in] == pytest.approx(delay, abs=step + 0.01)
    assert t_leave - t[i_arr] > delay + 2.0
