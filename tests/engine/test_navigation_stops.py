"""Stops without a delay in the ArduCopter 4.x model (issue 17): the last waypoint before a
landing or an RTL, and the RTL's points, are a rest of zero time in the sampled route
(``engine.navigation.REST_S``), so the kernel's stop rule (``engine.core.guidance
.reference_clock``) holds the reference there until the vehicle is within WPNAV_RADIUS, as
``AC_WPNav::advance_wp_target_along_track`` and ``ModeAuto::verify_nav_wp`` do."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from engine.api import SimOptions, simulate
from engine.core import layout as L
from engine.mission import LEG_LAND, MissionSpec
from engine.nav_legs import SAMPLE_S
from engine.navigation import plan_arducopter
from tests.engine.test_track_scaler import STOP, _lagging_run, _vehicle

#: A 40 m leg north and a landing there: the waypoint before the landing is a stop without a
#: delay (no take-off, no return).
LAND_AFTER = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10]]), takeoff=False,
                         return_to_start=False, land=True)  # fmt: skip


def _zero_rests(route: np.ndarray) -> np.ndarray:
    """Rows ``k`` where the route rests at one point from row ``k`` to ``k + 1`` for less
    than a millisecond (a stop without a delay)."""
    same = np.all(route[1:, :3] == route[:-1, :3], axis=1)
    short = np.diff(route[:, L.R_T]) < 1e-3
    return np.flatnonzero(same & short)


def test_a_stop_without_a_delay_is_a_rest_of_zero_time() -> None:
    """The last waypoint before a landing, the points of an RTL and the last waypoint before
    it are stops (not fast waypoints): the route rests there for REST_S (two rows at the
    arrival point), from the S-curve's arrival on, and the next leg starts at the arrival as
    before. Fast waypoints, the take-off and a delay (already a rest) get none."""
    from engine.navigation import REST_S

    vehicle = _vehicle()
    plan = plan_arducopter(LAND_AFTER, vehicle)
    rests = _zero_rests(plan.route)
    assert rests.size == 1
    k = int(rests[0])
    assert plan.route[k, L.R_T] == plan.waypoint_times_s[1]  # the S-curve's arrival
    assert plan.route[k + 1, L.R_T] - plan.route[k, L.R_T] == pytest.approx(REST_S, rel=1e-6)
    assert plan.route[k, :3] == pytest.approx([40.0, 0.0, -10.0], abs=1e-9)
    assert plan.route[k, L.R_HOLD] == plan.route[k + 1, L.R_HOLD] == 0.0
    assert plan.route[k + 1, L.R_KIND] == plan.route[k, L.R_KIND] == 1.0  # the arriving leg's
    assert plan.route[k + 2, 2] > plan.route[k, 2]  # then down, at once
    # An RTL: the last waypoint, the climb to RTL_ALT and the point above home are stops.
    rtl = replace(LAND_AFTER, return_to_start=True, takeoff=True)
    v = _vehicle(rtl_alt_m=15.0, rtl_speed_m_s=4.0)
    assert _zero_rests(plan_arducopter(rtl, v).route).size == 3
    # No stop without a delay: no rest (the corner is flown through, the end is the end).
    corner = replace(STOP, hold_s=None)
    assert _zero_rests(plan_arducopter(corner, vehicle).route).size == 0
    delayed = plan_arducopter(replace(STOP, takeoff=True), vehicle).route
    assert _zero_rests(delayed).size == 0
    times = delayed[:-1, L.R_T]
    assert np.allclose(times, SAMPLE_S * np.arange(times.size), atol=1e-9)  # the 0.1 s grid


def test_a_stop_without_a_delay_waits_for_the_radius_and_goes_on_at_once() -> None:
    """The last waypoint before a landing: the slow vehicle of
    test_a_stops_delay_starts_once_the_vehicle_is_within_the_radius arrives metres behind;
    the reference time stands still at the arrival while the vehicle is outside the radius
    (``AC_WPNav``: a waypoint that is not a fast waypoint is reached once the S-curve
    finished and the vehicle is within WPNAV_RADIUS; ``ModeAuto::verify_nav_wp`` then moves
    on at once without a delay), then the landing starts in the next step."""
    run = _lagging_run(LAND_AFTER, 0.02, 1.0, 60.0)
    route, t, tau, wait = run["route"], run["t"], run["tau"], run["wait"]
    dist = np.linalg.norm(run["pos"] - np.array([40.0, 0.0, -10.0]), axis=1)
    arrival = route[int(_zero_rests(route)[0]), L.R_T]
    waiting = np.flatnonzero(wait != 0.0)
    assert waiting.size and np.all(np.diff(waiting) == 1)
    i0, i1 = waiting[0], waiting[-1]
    assert np.all(tau[i0 : i1 + 1] == arrival)
    assert np.all(dist[i0 : i1 + 1] > 2.0) and dist[i1 + 1] <= 2.0
    wait_s = t[i1 + 1] - t[i0]
    assert wait_s == pytest.approx((dist[i0] - 2.0) / 1.0, abs=0.02) and wait_s > 3.0
    assert tau[i1 + 1] == arrival and tau[i1 + 2] == pytest.approx(arrival + 0.01, abs=1e-9)


def test_a_sluggish_vehicle_is_within_the_radius_when_the_landing_starts() -> None:
    """Through the kernel: the M690A with slow rate loops (2 rad/s) lags the S-curve to the
    last waypoint before a landing by metres and swings past it; the reference waits at the
    stop (zero delay) until the vehicle is within WPNAV_RADIUS, so the descent starts with
    the vehicle inside it (measured 1.98 m at the first output sample with the landing leg,
    38.4 s after the arrival; on main 546ad50, without the rest, the descent started at the
    arrival with the vehicle 4.10 m away). ``leg`` is the reference's row."""
    mission = MissionSpec(np.array([[0, 0, -10.0], [60, 0, -10], [60, 30, -10]]),
                          takeoff=False, return_to_start=False, land=True)  # fmt: skip
    v = _vehicle(rate_bandwidth_rad_s=2.0)
    plan = plan_arducopter(mission, v)
    r = simulate(mission, v, options=SimOptions(dt_s=0.005))
    assert r.outcome == "completed"
    t, row = r.column("time_s"), plan.route[r.column("leg").astype(int)]
    xyz = np.column_stack([r.column("x_m"), r.column("y_m"), r.column("z_m")])
    dist = np.linalg.norm(xyz - np.array([60.0, 30.0, -10.0]), axis=1)
    i_arr = np.flatnonzero(row[:, L.R_T] > plan.waypoint_times_s[2])[0]  # S-curve arrived
    i_go = np.flatnonzero(row[:, L.R_KIND] == LEG_LAND)[0]  # the landing started
    assert dist[i_arr] > 2.0
    # The output sample after the release (the vehicle moves < 0.5 m/s here: < 0.05 m).
    assert dist[i_go] <= 2.0 + 0.05
    assert t[i_go] - t[i_arr] > 10.0  # it swung past and took that long to come back
    assert xyz[i_go, 2] == pytest.approx(-10.0, abs=0.6)  # still at the waypoint's height


@pytest.mark.parametrize("name", ["corner", "delay"])
def test_where_no_stop_changed_the_route_is_the_one_without_rests(
        name: str, monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    """Missions whose stops have a delay or end the mission: the same route, bit for bit, as
    with the zero-time rests taken out, so the kernel flies the same series as before them.
    (A pinned hash of the flown series would also pin the kernel's bits and the CPU's FMA.)"""
    import engine.navigation as nav

    three = np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -10]])
    hold = np.array([0.0, 6.0, 0.0]) if name == "delay" else None
    mission = MissionSpec(three, hold_s=hold, return_to_start=False, land=False)
    route = plan_arducopter(mission, _vehicle()).route
    monkeypatch.setattr(nav, "_stop_arrivals", lambda *a: np.zeros(0))
    assert np.array_equal(route, plan_arducopter(mission, _vehicle()).route)
