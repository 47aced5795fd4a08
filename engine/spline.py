"""ArduCopter 4.x spline legs (NAV_SPLINE_WAYPOINT), numpy/Python only, no kernel code.

Written from ArduPilot's ``libraries/AP_Math/SplineCurve.cpp`` and
``libraries/AC_WPNav/AC_WPNav.cpp`` (``set_spline_destination``,
``set_spline_destination_next``, ``set_wp_destination_next``):

* The leg is a cubic Hermite segment from origin ``P0`` to destination ``P1`` in a spline
  time ``u`` in [0, 1] (``SplineCurve::update_solution``): ``P(u) = P0 + V0 u +
  (3 (P1 - P0) - 2 V0 - V1) u^2 + (2 (P0 - P1) + V0 + V1) u^3``. Where ``|V0| + |V1|``
  exceeds 4 ``|P1 - P0|`` (SPLINE_FACTOR) both are scaled down to that sum.
* Origin vector ``V0``: zero when the vehicle stops at the origin; after a leg flown through,
  the previous spline's (unscaled) destination vector, or the previous straight leg's vector.
  Destination vector ``V1``: zero at a stop (a delay, the last waypoint, anything but a
  waypoint next); before a spline, ``next destination - this origin``; before a straight
  leg, that leg's vector.
* Speed along the curve (``SplineCurve::calc_dt_speed_max``, 400 Hz as
  ``advance_target_along_track``; a leg over :data:`MAX_STEPS` steps takes a coarser step):
  WPNAV_SPEED (or the leg's DO_CHANGE_SPEED) and WPNAV_SPEED_UP/DN resolved along the
  tangent; the lateral acceleration ``v^2 / R`` held to
  LATERAL_ACCEL_SCALER = 0.5 of WPNAV_ACCEL/ACCEL_Z resolved along the normal, i.e.
  ``v <= sqrt(0.5 WPNAV_ACCEL R)`` on a level curve; a speed from which it can slow to the
  destination's speed at TANGENTIAL_ACCEL_SCALER = 0.5 of the acceleration limit; and the speed
  changing by at most that acceleration per step.
* Joins: a straight leg flown into a spline ends at the spline's origin speed (its S-curve's
  destination speed, ``set_destination_speed_max``); a straight leg after a spline starts at
  the spline's end speed (``set_origin_speed_max``), each end in closed form as the firmware
  rebuilds it (:func:`engine.scurve.join_profile`, ``SCurve::calculate_path``). A spline
  before a straight leg ends at no more than that leg's rest-to-rest peak speed (what
  ``set_origin_speed_max`` returns to ``set_wp_destination_next``); a straight leg between
  two splines takes each end's speed on its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from engine.mission import LEG_WAYPOINT, MissionSpec
from engine.nav_legs import Leg
from engine.scurve import join_profile, kinematic_limit, leg_profile, snap_limit
from engine.vehicle import AutopilotParams

__all__ = ["SPLINE_DT_S", "SplinePath", "hermite", "spline_flags", "spline_legs", "spline_path"]

#: Integration step (s): ArduCopter advances the spline target at 400 Hz.
SPLINE_DT_S = 0.0025
#: Steps of a leg at WPNAV_SPEED along 1.5 x its chord (an estimate of its arc) above which
#: the step grows (to at most 50 ms): a long spline is planned in a bounded time (at about
#: 30 us a step in Python) rather than at 400 Hz for many minutes of flight.
MAX_STEPS = 20_000
SPLINE_FACTOR = 4.0
LATERAL_ACCEL_SCALER = 0.5
TANGENTIAL_ACCEL_SCALER = 0.5


@dataclass(frozen=True)
class Limits:
    """Speeds and accelerations of a leg: WPNAV_SPEED (or DO_CHANGE_SPEED), _UP, _DN,
    WPNAV_ACCEL, WPNAV_ACCEL_Z."""

    speed_xy: float
    speed_up: float
    speed_down: float
    accel_xy: float
    accel_z: float


@dataclass(frozen=True)
class SplinePath:
    """A spline leg flown: positions ``pos`` (NED, m) at local times ``times`` (s), the
    target speed there, the destination vector (for the next spline's origin) and the end
    speed."""

    times: NDArray[np.float64]
    pos: NDArray[np.float64]
    speed: NDArray[np.float64]
    dest_vector: NDArray[np.float64]
    end_speed: float

    @property
    def duration_s(self) -> float:
        return float(self.times[-1])

    def disp(self, tau: NDArray[np.float64]) -> NDArray[np.float64]:
        """Displacement from the origin at local times ``tau`` (clipped to the leg)."""
        d = self.pos - self.pos[0]
        return np.column_stack([np.interp(tau, self.times, d[:, k]) for k in range(3)])


def spline_flags(mission: MissionSpec, kinds: list[int], sources: list[int]) -> list[bool]:
    """Per leg, whether it is a spline: a waypoint leg ending at a waypoint flagged in
    ``mission.spline``."""
    if mission.spline is None or not mission.spline.any():
        return [False] * len(kinds)
    src = (np.arange(mission.spline.size) if mission.source_indices is None
           else mission.source_indices)  # fmt: skip
    flagged = {int(s) for s in src[mission.spline]}
    return [k == LEG_WAYPOINT and s in flagged for k, s in zip(kinds, sources, strict=True)]


def hermite(p0: NDArray[np.float64], p1: NDArray[np.float64], v0: NDArray[np.float64],
            v1: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """The four coefficients (rows) of the Hermite segment, with the SPLINE_FACTOR scaling."""
    vel_len = float(np.linalg.norm(v0) + np.linalg.norm(v1))
    pos_len = float(np.linalg.norm(p1 - p0)) * SPLINE_FACTOR
    if vel_len > pos_len:
        v0, v1 = v0 * (pos_len / vel_len), v1 * (pos_len / vel_len)
    return np.array([p0, v0, -3.0 * p0 - 2.0 * v0 + 3.0 * p1 - v1, 2.0 * p0 + v0 - 2.0 * p1 + v1])


def _lim(x: float, y: float, z: float, xy: float, up: float, down: float) -> float:
    return kinematic_limit(math.hypot(x, y), z, xy, up, down)


def _state(c: list[list[float]], u: float, dist_delta: float, lim: Limits, dest: list[float],
           dest_speed: float) -> tuple[float, float, float, list[float]]:  # fmt: skip
    """``calc_dt_speed_max``: spline dt, speed limit, tangential accel limit, position."""
    u2, u3 = u * u, u * u * u
    p = [c[0][k] + c[1][k] * u + c[2][k] * u2 + c[3][k] * u3 for k in range(3)]
    v = [c[1][k] + 2.0 * c[2][k] * u + 3.0 * c[3][k] * u2 for k in range(3)]
    a = [2.0 * c[2][k] + 6.0 * c[3][k] * u for k in range(3)]
    vl = math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2)
    if vl > 0.0:
        t = [x / vl for x in v]
        dt = dist_delta / vl
    else:  # direction from the acceleration (or the jerk) where the curve's speed is zero
        al = math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2)
        if al > 0.0:
            t, dt = [x / al for x in a], math.sqrt(2.0 * dist_delta / al)
        else:
            j = [6.0 * x for x in c[3]]
            jl = math.sqrt(j[0] ** 2 + j[1] ** 2 + j[2] ** 2)
            t, dt = [x / jl for x in j], (6.0 * dist_delta / jl) ** (1.0 / 3.0)
    at = a[0] * t[0] + a[1] * t[1] + a[2] * t[2]
    an = [a[k] - t[k] * at for k in range(3)]
    anl = math.sqrt(an[0] ** 2 + an[1] ** 2 + an[2] ** 2)
    v_tan = _lim(t[0], t[1], t[2], lim.speed_xy, lim.speed_up, lim.speed_down)
    a_norm = (LATERAL_ACCEL_SCALER * _lim(an[0], an[1], an[2], lim.accel_xy, lim.accel_z,
                                          lim.accel_z)) if anl > 0.0 else 0.0  # fmt: skip
    if a_norm > 0.0 and anl > 0.0 and vl > 0.0 and anl / a_norm > (vl / v_tan) ** 2:
        speed_max = vl / math.sqrt(anl / a_norm)
    else:
        speed_max = v_tan
    accel_max = TANGENTIAL_ACCEL_SCALER * _lim(t[0], t[1], t[2], lim.accel_xy, lim.accel_z,
                                               lim.accel_z)  # fmt: skip
    dist = math.dist(dest, p)
    speed_max = min(speed_max, math.sqrt(2.0 * accel_max * dist + dest_speed**2))
    return dt, speed_max, accel_max, p


def spline_step_s(chord_m: float, speed_m_s: float) -> float:
    """The integration step of a spline leg: 400 Hz unless it would take over
    :data:`MAX_STEPS` steps (a leg over 50 s long)."""
    est = 1.5 * chord_m / max(speed_m_s, 0.1) / MAX_STEPS
    return min(0.05, max(SPLINE_DT_S, est))


def origin_speed_max(coef: NDArray[np.float64], lim: Limits) -> float:
    """The speed limit at the spline's origin (``_origin_speed_max``)."""
    c = coef.tolist()
    return _state(c, 0.0, 0.0, lim, c[0], math.inf)[1]


def spline_path(p0: NDArray[np.float64], p1: NDArray[np.float64], v0: NDArray[np.float64],
                v1: NDArray[np.float64], lim: Limits, start_speed: float,
                dest_speed_max: float) -> SplinePath:  # fmt: skip
    """Fly the Hermite leg from ``start_speed`` (``advance_target_along_track``); the speed
    at the destination is limited to ``dest_speed_max`` (0 at a stop)."""
    c = hermite(p0, p1, v0, v1).tolist()
    dest = [float(x) for x in p1]
    dt = spline_step_s(float(np.linalg.norm(p1 - p0)), lim.speed_xy)
    times, pos, speeds = [0.0], [list(p0)], [start_speed]
    u, speed, t = 0.0, start_speed, 0.0
    for _ in range(50 * MAX_STEPS):  # bounded; a leg ends well before (speed > 0 after a step)
        dt_u, speed_max, accel_max, _ = _state(c, u, speed * dt, lim, dest, dest_speed_max)
        speed = min(max(speed_max, speed - accel_max * dt), speed + accel_max * dt)
        u += dt_u
        t += dt
        times.append(t)
        speeds.append(speed)
        if u >= 1.0:
            break
        uu = u * u
        pos.append([c[0][k] + c[1][k] * u + c[2][k] * uu + c[3][k] * uu * u for k in range(3)])
    pos.append(dest)
    return SplinePath(np.array(times), np.array(pos), np.array(speeds), v1.copy(), speed)


def spline_legs(mission: MissionSpec, legs: list[Leg], ap: AutopilotParams,
                g: float) -> tuple[list[Leg], dict[int, SplinePath]]:  # fmt: skip
    """The legs of ``mission`` with its spline legs flown (module docstring): the legs, the
    straight ones joined to a spline with their cut S-curves and the spline ones with the
    flown duration in their profile, and the flown path of each spline leg by index. A
    mission without splines gets its legs back unchanged and no path."""
    flags = spline_flags(mission, [leg.kind for leg in legs], [leg.source for leg in legs])
    if not any(flags):
        return legs, {}
    n = len(legs)
    ends = [leg.start + leg.unit * leg.length_m for leg in legs]
    lims = [Limits(leg.speed, ap.max_climb_m_s, ap.max_descent_m_s, ap.max_accel_m_s2,
                   ap.max_vertical_accel_m_s2) for leg in legs]  # fmt: skip
    # Geometry first (tangent rules), then the speeds forward.
    v0s: dict[int, NDArray[np.float64]] = {}
    v1s: dict[int, NDArray[np.float64]] = {}
    for i in range(n):
        if not flags[i]:
            continue
        zero = np.zeros(3)
        prev_fast = i > 0 and legs[i - 1].fast
        if not prev_fast:
            v0s[i] = zero
        elif flags[i - 1]:
            v0s[i] = v1s[i - 1]  # the previous spline's destination vector (unscaled)
        else:
            v0s[i] = ends[i - 1] - legs[i - 1].start
        if not legs[i].fast or i + 1 == n:
            v1s[i] = zero
        elif flags[i + 1]:
            v1s[i] = ends[i + 1] - legs[i].start
        else:
            v1s[i] = ends[i + 1] - legs[i + 1].start
    o_max = {i: origin_speed_max(hermite(legs[i].start, ends[i], v0s[i], v1s[i]), lims[i])
             for i in v0s if np.any(v0s[i] != 0.0)}  # fmt: skip
    snap = snap_limit(ap.wp_jerk_m_s3, ap.input_tc_s, ap.max_angular_accel_rad_s2, g)
    out = list(legs)
    paths: dict[int, SplinePath] = {}
    carried = 0.0  # speed at the end of the previous leg where it is joined to this one
    for i, leg in enumerate(legs):
        joined_in = i > 0 and legs[i - 1].fast and (flags[i - 1] or flags[i])
        v_in = carried if joined_in else 0.0
        if flags[i]:
            nxt_fast = leg.fast and i + 1 < n
            if not nxt_fast:
                v_dest = 0.0
            elif flags[i + 1]:
                v_dest = o_max.get(i + 1, 0.0)
            else:
                # set_wp_destination_next after a spline: the spline ends at what the straight
                # leg's set_origin_speed_max returns, at most its rest-to-rest peak speed.
                nl = legs[i + 1]
                v_dest = leg_profile(nl.length_m, nl.speed_limit, nl.accel_limit,
                                     ap.wp_jerk_m_s3, snap).speed_m_s  # fmt: skip
            path = spline_path(leg.start, ends[i], v0s[i], v1s[i], lims[i], v_in, v_dest)
            paths[i] = path
            out[i] = replace(leg, profile=replace(leg.profile, duration_s=path.duration_s))
            carried = path.end_speed
            continue
        v_out = o_max.get(i + 1, 0.0) if leg.fast and i + 1 < n and flags[i + 1] else 0.0
        if v_in > 0.0 or v_out > 0.0:
            prof = join_profile(leg.length_m, leg.speed_limit, leg.accel_limit,
                                ap.wp_jerk_m_s3, snap, v_in, v_out)  # fmt: skip
            out[i] = replace(leg, profile=prof)
            carried = float(prof.at(prof.duration_s)[1])
        else:
            carried = 0.0
    return out, paths
