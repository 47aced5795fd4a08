"""ArduCopter S-curve navigation (engine.navigation, engine.scurve) against closed forms."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from engine.api import SimOptions, simulate
from engine.errors import InvalidParameterError
from engine.mission import MissionSpec
from engine.navigation import flight_route, flown_distance_m, plan_arducopter, waypoint_passes
from engine.presets import M690A
from engine.scurve import leg_profile, snap_limit
from engine.segments import segment_result
from engine.vehicle import AutopilotParams, VehicleParams

#: ArduCopter's raised-cosine jerk pulse lasts tj = J pi / (2 S); with the snap limit
#: S = 0.5 J pi / (2 ATC_INPUT_TC) (the M690A's angular-acceleration cap is not reached),
#: tj = 2 ATC_INPUT_TC = 0.3 s whatever the jerk.
TJ = 0.3


def _vehicle(**changes: object) -> VehicleParams:
    return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter",
                                                **changes))  # fmt: skip


def _line(points: list[list[float]], **kw: object) -> MissionSpec:
    return MissionSpec(np.array(points, dtype=float), takeoff=False, return_to_start=False,
                       land=False, **kw)  # type: ignore[arg-type]  # fmt: skip


def _closed_form_leg_time(length: float, v: float, a: float, j: float) -> float:
    """Rest-to-rest time of a leg long enough to reach ``v``: each speed change ramps the
    acceleration over 2 tj + t2 (raised-cosine pulses of tj plus t2 of constant jerk) to
    A = j (tj + t2) <= a and back, so dv = A (2 tj + t2 + t4)."""
    if a / j < TJ:  # one pulse overshoots a: shortened at the same snap to tj' = sqrt(a tj / j)
        t_acc = v / a + 2.0 * math.sqrt(a * TJ / j)
    elif a * (a / j + TJ) >= v:  # jerk-limited: u (u + tj) = v / j with u = tj + t2, no t4
        u = 0.5 * (-TJ + math.sqrt(TJ * TJ + 4.0 * v / j))
        t_acc = 2.0 * (u + TJ)
    else:  # acceleration-limited: t4 = v / a - (a / j + tj)
        t_acc = v / a + a / j + TJ
    cruise = (length - v * t_acc) / v  # the speed changes average v / 2 each
    return 2.0 * t_acc + cruise


def test_snap_gives_the_pulse_time() -> None:
    sm = snap_limit(1.0, 0.15, M690A.autopilot.max_angular_accel_rad_s2)
    assert math.isclose(1.0 * math.pi / (2.0 * sm), TJ)


@pytest.mark.parametrize(("length", "speed", "accel", "jerk"),
                         [(100.0, 5.0, 2.5, 1.0), (200.0, 8.0, 1.0, 5.0), (60.0, 3.0, 2.5, 0.5)])
def test_single_leg_time_is_the_closed_form(length: float, speed: float, accel: float,
                                            jerk: float) -> None:  # fmt: skip
    vehicle = _vehicle(max_accel_m_s2=accel, wp_jerk_m_s3=jerk)
    plan = plan_arducopter(_line([[0, 0, -10], [length, 0, -10]], cruise_speed_m_s=speed),
                           vehicle)  # fmt: skip
    assert plan.duration_s == pytest.approx(_closed_form_leg_time(length, speed, accel, jerk),
                                            abs=1e-9)  # fmt: skip
    route = plan.route
    assert route[-1, :3] == pytest.approx([length, 0.0, -10.0], abs=1e-9)
    speeds = np.linalg.norm(np.diff(route[:, :3], axis=0), axis=1) / np.diff(route[:, 7])
    assert speeds.max() == pytest.approx(speed, abs=1e-6)


def test_short_leg_fills_its_length_below_the_speed() -> None:
    sm = snap_limit(1.0, 0.15, 6.0)
    p = leg_profile(4.0, 5.0, 2.5, 1.0, sm)
    a, v, s = p.at(np.array([p.duration_s, p.duration_s / 2]))
    assert s[0] == pytest.approx(4.0, abs=1e-9)
    assert v[0] == pytest.approx(0.0, abs=1e-9) and a[0] == pytest.approx(0.0, abs=1e-9)
    assert 0.5 < p.speed_m_s < 5.0 and v[1] == pytest.approx(p.speed_m_s, abs=1e-9)


def _corner(**changes: object) -> tuple[np.ndarray, float, float, float]:
    """A 90 degree corner at (100, 0): its cut distance, speed there and the horizontal
    acceleration of the reference at the corner's mid point."""
    radius = float(changes.pop("radius", 2.0))  # type: ignore[arg-type]
    mission = _line([[0, 0, -10], [100, 0, -10], [100, 100, -10]], waypoint_radius_m=radius)
    plan = plan_arducopter(mission, _vehicle(**changes))
    r = plan.route
    d = np.linalg.norm(r[:, :3] - [100.0, 0.0, -10.0], axis=1)
    k = int(np.argmin(d))
    vel = np.gradient(r[:, :3], r[:, 7], axis=0)
    acc = np.gradient(vel, r[:, 7], axis=0)
    assert r[k, 7] == pytest.approx(plan.waypoint_times_s[1], abs=0.06)
    return r, float(d[k]), float(np.hypot(*vel[k, :2])), float(np.hypot(*acc[k, :2]))


def test_corner_cut_is_the_waypoint_radius() -> None:
    _, cut, speed, _ = _corner(radius=2.0)
    # The blend starts at the first moment its mid point is within WPNAV_RADIUS.
    assert 1.9 < cut <= 2.0
    assert 0.5 < speed < 5.0


def test_corner_acceleration_limits_a_wide_corner() -> None:
    for accel_c in (1.0, 2.0):
        _, cut, _, acc = _corner(radius=50.0, wp_accel_c_m_s2=accel_c)
        # The radius does not bind: the blend starts once the mid point's horizontal
        # acceleration falls below WPNAV_ACCEL_C (0.1 s sampling of the route: 5 %).
        assert cut < 50.0
        assert acc == pytest.approx(accel_c, rel=0.05)
    _, _, slow, _ = _corner(radius=50.0, wp_accel_c_m_s2=1.0)
    _, _, fast, _ = _corner(radius=50.0, wp_accel_c_m_s2=2.0)
    assert fast > slow


def test_a_reversal_is_turned_as_the_firmware_blends_it() -> None:
    """SCurve::advance_target_along_track blends the next leg in at the first moment the turn's
    mid point is within WPNAV_RADIUS, slower than the legs and below WPNAV_ACCEL_C. At the end
    of a leg the raised-cosine jerk brings the acceleration to zero, so even a reversal meets
    them, later the lower WPNAV_ACCEL_C: at 0.1 m/s^2 the blend comes in the last moments
    (nearly a stop at the waypoint, nearly the two legs' rest-to-rest times); at the default
    (2 x ACCEL) well before, through the waypoint's radius, seconds sooner."""
    speed, accel, jerk = 5.0, 2.5, 1.0
    rest_to_rest = 2.0 * _closed_form_leg_time(60.0, speed, accel, jerk)
    back = _line([[0, 0, -10], [60, 0, -10], [0, 0, -10]], cruise_speed_m_s=speed)
    late = plan_arducopter(back, _vehicle(wp_accel_c_m_s2=0.1))
    turned = plan_arducopter(back, _vehicle())
    assert rest_to_rest - 0.5 < late.duration_s < rest_to_rest
    assert turned.duration_s < late.duration_s - 3.0

    def miss(plan):
        return np.linalg.norm(plan.route[:, :3] - [60.0, 0.0, -10.0], axis=1).min()

    assert miss(late) < 0.2 < miss(turned) < back.waypoint_radius_m


def test_default_corner_acceleration_is_twice_wpnav_accel() -> None:
    a = _corner(radius=50.0)
    b = _corner(radius=50.0, wp_accel_c_m_s2=2.0 * M690A.autopilot.max_accel_m_s2)
    assert np.array_equal(a[0], b[0])


def test_a_delay_stops_at_the_waypoint_and_the_kernel_follows() -> None:
    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]]),
                          hold_s=np.array([0.0, 6.0, 0.0]), return_to_start=False,
                          land=False)  # fmt: skip
    vehicle = _vehicle()
    plan = plan_arducopter(mission, vehicle)
    r = plan.route
    at_wp = np.linalg.norm(r[:, :3] - [40.0, 0.0, -10.0], axis=1) < 1e-9
    held = r[at_wp, 7]
    assert held.max() - held.min() >= 6.0 - 0.1  # the reference rests there for the delay
    result = simulate(mission, vehicle, options=SimOptions(dt_s=0.002))
    assert result.outcome == "completed"
    passes = waypoint_passes(result.series, mission)
    assert passes[1]["miss_m"] is not None and passes[1]["miss_m"] < 0.5
    t = result.column("time_s")
    ground = np.hypot(result.column("vn_m_s"), result.column("ve_m_s"))
    window = (t > held.min() + 2.0) & (t < held.max())
    assert ground[window].max() < 0.3
    # The track scaler holds the reference back a little at each start and stop (2.2 s in
    # all here, tests/engine/test_track_scaler.py).
    assert result.flight_time_s == pytest.approx(plan.duration_s, abs=3.0)
    # With the S-curve's acceleration fed forward the kernel stops within 0.15 m of each
    # waypoint (1.2 m past it with velocity feed-forward only), so the track is barely longer.
    assert 90.0 <= flown_distance_m(result.series) <= 90.0 * 1.02
    assert result.summary()["distance_flown_m"] == flown_distance_m(result.series)
    assert [w["index"] for w in result.summary()["waypoints"]] == [0, 1, 2]
    # The per-manoeuvre table cuts the sampled reference at the waypoints, the delay a hover.
    names = [(s.name, s.source_index) for s in segment_result(result).segments]
    assert names == [("takeoff", -1), ("leg_ns", 1), ("hover", 1), ("leg_ew", 2)]
    hover = segment_result(result).segments[2]
    assert hover.duration_s == pytest.approx(6.0, abs=0.15)


def test_lookahead_stays_the_default_and_bad_model_is_named() -> None:
    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10]]))
    assert np.isnan(flight_route(mission, M690A)[:, 7]).all()
    assert np.isfinite(flight_route(mission, _vehicle())[:, 7]).all()
    with pytest.raises(InvalidParameterError) as err:
        AutopilotParams(navigation="px5")  # type: ignore[arg-type]
    assert err.value.field == "autopilot.navigation"


def test_a_batch_shares_one_navigation_model() -> None:
    from engine.api import WindSpec
    from engine.batch import simulate_batch

    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10]]))
    with pytest.raises(InvalidParameterError) as err:
        simulate_batch(mission, [M690A, _vehicle()], [WindSpec()] * 2, SimOptions(dt_s=0.01))
    assert err.value.field == "vehicles"
    with pytest.raises(InvalidParameterError) as err:
        simulate_batch(mission, [_vehicle()] * 2, [WindSpec()] * 2, SimOptions(dt_s=0.01),
                       cruise_speeds=[4.0, 6.0])  # fmt: skip
    assert err.value.field == "cruise_speeds"
