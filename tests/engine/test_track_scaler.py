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
