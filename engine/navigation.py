"""Navigation models: how the autopilot turns a mission into a flown reference.

``AutopilotParams.navigation`` chooses one per vehicle:

* ``"lookahead"`` (default): the paper's lookahead waypoint follower (``build_route``).
* ``"arducopter"``: ArduCopter 4.x S-curve waypoint navigation (``AC_WPNav`` with
  ``AP_Math/SCurve.cpp``). Each straight leg is a rest-to-rest S-curve
  (:mod:`engine.scurve`; WPNAV_SPEED or the leg's DO_CHANGE_SPEED, WPNAV_SPEED_UP/DN =
  ``max_climb_m_s``/``max_descent_m_s``, WPNAV_ACCEL = ``max_accel_m_s2``, WPNAV_ACCEL_Z =
  ``max_vertical_accel_m_s2``, WPNAV_JERK = ``wp_jerk_m_s3``). At a waypoint that is flown
  through, the next leg starts while this one decelerates and the two add up (the corner),
  as ``SCurve::advance_target_along_track`` does: at the first moment after this leg's
  deceleration began, with no more of it left than the next leg's acceleration, at which
  the blend's mid point lies within WPNAV_RADIUS (``waypoint_radius_m``) of the waypoint,
  its horizontal acceleration is below WPNAV_ACCEL_C (``wp_accel_c_m_s2``; None: twice
  WPNAV_ACCEL, the default since Copter 4.5, ArduPilot PR #25928; PR #22431 added the
  parameter in 4.4 with 0 meaning 1x) and its vertical one below WPNAV_ACCEL_Z. A waypoint
  with a delay, the last waypoint, and the points before a return or a landing are stops.
  The take-off is a vertical S-curve at WPNAV_SPEED_UP; the landing descends at
  WPNAV_SPEED_DN to LAND_ALT_LOW, then at LAND_SPEED (an approximation of the land
  controller's own profile).

  Spline waypoints (``MissionSpec.spline``) are flown on ArduCopter's Hermite curve
  (:mod:`engine.spline`), joined to the straight legs at the speed carried over.

* ``"arducopter_legacy"``: ArduCopter 3.x-4.0 (:mod:`engine.nav_legacy`).
* ``"px4"``: the PX4 multicopter mission trajectory (:mod:`engine.nav_px4`).

A firmware reference is sampled every :data:`SAMPLE_S` and handed to the kernel as a
timed route (``engine.core.guidance.guide_timed``). The ArduCopter 4.x reference is flown as
the firmware flies it: its clock waits for a vehicle that lags (the track scaler of
``AC_WPNav::advance_wp_target_along_track``) and its acceleration is fed forward
(``engine.api.track_scaler`` sets the run's inputs; ``autopilot.pos_xy_p`` and
``autopilot.accel_feedforward``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from engine.core.passes import pass_indices
from engine.mission import LEG_RETURN, LEG_WAYPOINT, MissionSpec, build_route
from engine.nav_legacy import plan_legacy
from engine.nav_legs import SAMPLE_S, Leg, NavPlan, mission_legs, sampled_route, sources
from engine.nav_legs import waypoint_times as _waypoint_times
from engine.nav_px4 import plan_px4
from engine.spline import spline_legs
from engine.vehicle import VehicleParams

__all__ = ["SAMPLE_S", "NavPlan", "flight_route", "plan_arducopter", "plan_legacy", "plan_px4"]

#: Step (s) of the search for the moment a corner blend starts (ArduCopter checks at 400 Hz).
_BLEND_STEP_S = 0.0025

#: Length (s) of the rest that marks a stop without a delay in the sampled route: two rows
#: at the waypoint, so that the kernel's stop rule (``engine.core.guidance.reference_clock``
#: holds the reference at a rest until the vehicle is within WPNAV_RADIUS) applies. The
#: firmware starts the next item in the loop in which the waypoint is reached
#: (``ModeAuto::verify_nav_wp`` with no delay), so the rest stands for zero time: the kernel
#: needs two distinct row times, and nothing after the rest is shifted by it (the next leg
#: starts at the arrival; its S-curve moves ~1e-30 m in 1 us).
REST_S = 1e-6


def flight_route(mission: MissionSpec, vehicle: VehicleParams) -> NDArray[np.float64]:
    """The route the kernel flies for ``mission`` under the vehicle's navigation model."""
    nav = vehicle.autopilot.navigation
    if nav == "lookahead" or mission.times_s is not None:
        return build_route(mission)
    if nav == "arducopter_legacy":
        return plan_legacy(mission, vehicle).route
    if nav == "px4":
        return plan_px4(mission, vehicle).route
    return plan_arducopter(mission, vehicle).route


def _blend_start(this: Leg, nxt: Leg, earliest: float, radius: float,
                 accel_c: float) -> float:  # fmt: skip
    """Local time on ``this`` leg at which ``nxt`` starts (the corner's blend)."""
    p, q = this.profile, nxt.profile
    t_from = max(p.decel_start_s, p.duration_s - q.accel_end_s, earliest)
    if t_from >= p.duration_s:
        return p.duration_s
    tau = np.arange(t_from, p.duration_s, _BLEND_STEP_S)
    rem = p.duration_s - tau
    a1, v1, s1 = p.at(tau + 0.5 * rem)
    a2, v2, s2 = q.at(0.5 * rem)
    pos = np.outer(s1 - p.length_m, this.unit) + np.outer(s2, nxt.unit)
    vel = np.outer(v1, this.unit) + np.outer(v2, nxt.unit)
    acc = np.outer(a1, this.unit) + np.outer(a2, nxt.unit)
    ok = ((np.linalg.norm(pos, axis=1) < radius)
          & (np.linalg.norm(vel, axis=1) < min(p.speed_m_s, q.speed_m_s))
          & (np.hypot(acc[:, 0], acc[:, 1]) < accel_c)
          & (np.abs(acc[:, 2]) < min(this.accel_z, nxt.accel_z)))  # fmt: skip
    hit = np.flatnonzero(ok)
    return float(tau[hit[0]]) if hit.size else p.duration_s


def _stop_arrivals(legs: list[Leg], starts: NDArray[np.float64],
                   total: float) -> NDArray[np.float64]:  # fmt: skip
    """Reference times at which the S-curve arrives at a stop without a delay that another
    item follows: a waypoint (or an RTL point) that is not a fast waypoint, such as the last
    NAV_WAYPOINT before a landing or a return. (A take-off is complete once its target
    reaches the altitude, ``_AutoTakeoff::run``, with no radius: not a stop here; a landing
    leg's end is the touch-down.)"""
    out = [starts[i] + leg.profile.duration_s for i, leg in enumerate(legs[:-1])
           if not leg.fast and leg.hold_s <= 0.0 and leg.kind in (LEG_WAYPOINT, LEG_RETURN)
           and leg.length_m > 0.0]  # fmt: skip
    return np.array([t for t in out if 0.0 < t < total - 2.0 * REST_S])


def _with_rests(times: NDArray[np.float64],
                arrivals: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The sample times with a rest of :data:`REST_S` at each arrival (grid samples inside
    it, or within 1 ns of it, dropped) and the index of each rest's first row."""
    if arrivals.size == 0:
        return times, np.zeros(0, dtype=np.int64)
    keep = np.ones(times.size, dtype=bool)
    for t in arrivals:
        keep &= (times < t - 1e-9) | (times > t + REST_S + 1e-9)
    keep[0] = keep[-1] = True
    out = np.sort(np.concatenate([times[keep], arrivals, arrivals + REST_S]))
    return out, np.searchsorted(out, arrivals).astype(np.int64)


def plan_arducopter(mission: MissionSpec, vehicle: VehicleParams) -> NavPlan:
    """The ArduCopter S-curve reference of ``mission`` (module docstring)."""
    ap = vehicle.autopilot
    legs = mission_legs(mission, ap, vehicle.gravity_m_s2)
    legs, paths = spline_legs(mission, legs, ap, vehicle.gravity_m_s2)
    accel_c = ap.wp_accel_c_m_s2 or 2.0 * ap.max_accel_m_s2
    starts = np.zeros(len(legs))
    passes = np.zeros(len(legs))  # time each leg's end point counts as passed
    earliest = 0.0  # a leg becomes "this leg" once the previous corner's mid point is passed
    for i, leg in enumerate(legs):
        end = starts[i] + leg.profile.duration_s
        if i + 1 == len(legs):
            passes[i] = end
            break
        if leg.fast and i not in paths and i + 1 not in paths:
            tau = _blend_start(leg, legs[i + 1], earliest, mission.waypoint_radius_m, accel_c)
            starts[i + 1] = starts[i] + tau
            passes[i] = starts[i + 1] + 0.5 * (leg.profile.duration_s - tau)
            earliest = passes[i] - starts[i + 1]
        else:  # a stop, or a join to or from a spline (speed carried over, no blend)
            starts[i + 1] = end + leg.hold_s
            passes[i] = end
            earliest = 0.0
    total = float(max(starts[i] + legs[i].profile.duration_s for i in range(len(legs))))
    times = np.arange(0.0, total, SAMPLE_S)
    times = np.append(times[times < total - 1e-6], total)
    times, rests = _with_rests(times, _stop_arrivals(legs, starts, total))
    pos = np.tile(legs[0].start, (times.size, 1))
    active = np.zeros(times.size, dtype=np.int64)
    holds = np.zeros(times.size)
    for i, leg in enumerate(legs):
        if i in paths:
            pos += paths[i].disp(times - starts[i])
        else:
            _, _, s = leg.profile.at(times - starts[i])
            pos += np.outer(s, leg.unit)
        # Rows are labelled with the leg they fly until its end point is passed (the
        # corner's mid point), so per-leg reports cut at the waypoints.
        if i > 0:
            active[times > passes[i - 1] + legs[i - 1].hold_s + 1e-9] = i
        if leg.hold_s > 0.0:
            holds[np.searchsorted(times, passes[i] + leg.hold_s + 1e-9) - 1] = leg.hold_s
    # A stop without a delay: the arrival row and the next at one point (the rest belongs
    # to the leg that arrives, as a delay does).
    pos[rests + 1] = pos[rests]
    active[rests + 1] = active[rests]
    route = sampled_route(mission, legs, times, pos, active, holds)
    route[-1, :3] = pos[-1]
    return NavPlan(route=route, waypoint_times_s=_waypoint_times(mission, legs, passes),
                   duration_s=total)


def flown_distance_m(series: NDArray[np.float64]) -> float:
    """Distance (m, 3-D) along the flown track of a result's ``series`` (corners as cut)."""
    xyz = series[:, 1:4]
    return float(np.linalg.norm(np.diff(xyz, axis=0), axis=1).sum())


def waypoint_passes(series: NDArray[np.float64],
                    mission: MissionSpec) -> list[dict[str, float | int | None]]:  # fmt: skip
    """When and how fast each mission waypoint was passed in a flown ``series``.

    A waypoint counts as passed at the closest sample of the first stretch of the track,
    after the previous waypoint's pass, that comes within 1.5 x ``waypoint_radius_m`` + 1 m
    of it (the S-curve cuts a corner by up to WPNAV_RADIUS; the follower turns within its
    radius). Each row: ``index`` (source item), ``time_s``, ``ground_speed_m_s``,
    ``miss_m`` (closest distance) and ``leg_time_s`` (since the previous pass, or the start);
    None where the track never came that close.
    """
    t, xyz = series[:, 0], series[:, 1:4]
    ground = np.hypot(series[:, 4], series[:, 5])
    gate = 1.5 * mission.waypoint_radius_m + 1.0
    waypoints = np.ascontiguousarray(mission.waypoints_ned_m, dtype=np.float64)
    passed = np.empty(waypoints.shape[0], dtype=np.int64)
    pass_indices(np.ascontiguousarray(series, dtype=np.float64), waypoints, gate, passed)
    rows: list[dict[str, float | int | None]] = []
    last_t = 0.0
    for j, wp, k in zip(sources(mission), waypoints, passed.tolist(), strict=True):
        if k < 0:
            rows.append({"index": int(j), "time_s": None, "ground_speed_m_s": None,
                         "miss_m": None, "leg_time_s": None})  # fmt: skip
            continue
        rows.append({"index": int(j), "time_s": float(t[k]),
                     "ground_speed_m_s": float(ground[k]),
                     "miss_m": float(np.linalg.norm(xyz[k] - wp)),
                     "leg_time_s": float(t[k] - last_t)})  # fmt: skip
        last_t = float(t[k])
    return rows
