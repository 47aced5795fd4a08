"""Lookahead waypoint follower (the paper's "Waypoint Follower" block of the UAV Toolbox), and
the follower of a timed route (:func:`guide_timed`, a setpoint moving at the route's times).

The guidance state is a small float array ``gs``:

=====  ====================================================================
index  meaning
=====  ====================================================================
0      index of the route point the active leg ends at (1 .. m-1); on a timed route, the
       leg active at the current time
1      time spent holding at that point (s), -1 while not yet reached
2      commanded yaw (rad), kept when the carrot is straight above or below
3      1.0 once the last route point was reached
4      timed route with a track scaler: the reference time (s) the setpoint is at
5      its filtered time scale (ArduCopter's ``_track_scalar_dt``, 0..1)
6      time (s) of the previous guidance step
7-9    vehicle position north, east, down (m) at the previous guidance step
10     1.0 once the reference clock has run a step
11     1.0 while the reference waits at a stop for the vehicle to come within the radius
=====  ====================================================================
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit
from engine.core import autopilot as AP
from engine.core import layout as L

G_LEG, G_HOLD, G_YAW, G_DONE = 0, 1, 2, 3
G_TAU, G_SCALE, G_T_PREV, G_X_PREV, G_RUN = 4, 5, 6, 7, 10  # G_X_PREV + 0..2: N, E, D
G_WAIT = 11
NGS = 12

#: ArduCopter's margin in the track scaler, "a 5% buffer for short term variation".
TRACK_SCALER_MARGIN = 0.05

#: Radius (m) within which the final landing point counts as reached (touch-down).
LANDING_RADIUS_M = 0.3


@njit
def carrot(route: np.ndarray, k: int, x: float, y: float, z: float,
           lookahead_m: float) -> tuple[float, float, float]:  # fmt: skip
    """Carrot point on the leg ``route[k-1] -> route[k]``, ``lookahead_m`` ahead of the vehicle.

    The vehicle's position is projected on the leg; the carrot lies ``lookahead_m`` further
    along it, never beyond the leg's end point.
    """
    ax, ay, az = route[k - 1, L.R_X], route[k - 1, L.R_Y], route[k - 1, L.R_Z]
    dx, dy, dz = route[k, L.R_X] - ax, route[k, L.R_Y] - ay, route[k, L.R_Z] - az
    length = math.sqrt(dx * dx + dy * dy + dz * dz)
    if length < 1e-9:
        return route[k, L.R_X], route[k, L.R_Y], route[k, L.R_Z]
    inv = 1.0 / length
    along = ((x - ax) * dx + (y - ay) * dy + (z - az) * dz) * inv
    t = min(max(along, 0.0) + lookahead_m, length) * inv
    return ax + t * dx, ay + t * dy, az + t * dz


@njit
def advance(route: np.ndarray, gs: np.ndarray, x: float, y: float, z: float, radius_m: float,
            dt_s: float) -> None:  # fmt: skip
    """Switch to the next leg when the active point is reached (and its hold time has passed)."""
    k = int(gs[G_LEG])
    m = route.shape[0]
    last = k == m - 1
    radius = LANDING_RADIUS_M if (last and route[k, L.R_KIND] == 3) else radius_m
    ex, ey, ez = route[k, L.R_X] - x, route[k, L.R_Y] - y, route[k, L.R_Z] - z
    if gs[G_HOLD] < 0.0:
        if ex * ex + ey * ey + ez * ez > radius * radius:
            return
        gs[G_HOLD] = 0.0
    else:
        gs[G_HOLD] += dt_s
    if gs[G_HOLD] + 1e-12 < route[k, L.R_HOLD]:
        return
    if last:
        gs[G_DONE] = 1.0
        return
    gs[G_LEG] = k + 1
    gs[G_HOLD] = -1.0


#: Horizontal reference speed (m/s) above which a timed route's yaw follows its velocity.
TIMED_YAW_SPEED_M_S = 1.0


@njit
def _same_point(route: np.ndarray, k: int) -> bool:
    """Route rows ``k - 1`` and ``k`` at one point: the reference rests on that interval."""
    same: bool = (route[k, L.R_X] == route[k - 1, L.R_X]
                  and route[k, L.R_Y] == route[k - 1, L.R_Y]
                  and route[k, L.R_Z] == route[k - 1, L.R_Z])  # fmt: skip
    return same


@njit
def reference_clock(route: np.ndarray, gs: np.ndarray, t: float, x: float, y: float, z: float,
                    radius_m: float, ap_in: np.ndarray, c: int, W: int) -> float:  # fmt: skip
    """The reference time of a timed route with a track scaler (``ap_in[P_TRACK]`` > 0).

    ArduCopter 4.1+ (``AC_WPNav::advance_wp_target_along_track``) advances its S-curve by
    ``_track_scalar_dt * dt``: along the direction of the target velocity v_t (3-D),
    ``scaler = clamp(0.05 + (track_velocity - kP * track_error) / |v_t|, 0, 1)`` (1 where the
    target is at rest), low-pass filtered with the time constant WPNAV_ACCEL / WPNAV_JERK
    (``ap_in[P_TRACK + 1]``; the firmware's ``track_scaler_tc = 0.01 * get_wp_acceleration()
    / _wp_jerk``, cm/s² over m/s³): ``s += (scaler - s) * dt / tc``, the firmware's update, with
    ``dt / tc`` capped at 1 (reached only where a step is longer than the time constant).
    The target the vehicle flew to, and its velocity, are the previous step's autopilot
    inputs; the vehicle's velocity is its position difference over the step (no
    trigonometry, no library call: only square roots and divisions). Where the reference
    rests (a delay: samples at the same point, or past the route's end) its time runs with
    the clock, as the firmware's delay is a timer while the filter recovers towards 1.

    The stop rule of the same function: a waypoint that is not a "fast waypoint" is reached
    only once the S-curve finished *and* the vehicle is within WPNAV_RADIUS (``radius_m``,
    3-D) of it ("regular waypoints also require the copter to be within the waypoint
    radius"), and ``ModeAuto::verify_nav_wp`` starts the delay's timer only then. So where
    the reference arrives at a rest (route rows ``k`` and ``k + 1`` at one point: a delay)
    with the vehicle outside the radius, its time stops at the arrival row (``G_WAIT``)
    until the vehicle comes within the radius; the delay then runs in full. A fast waypoint
    (flown through, no rest in the route) never waits.
    """
    kp, tc = ap_in[AP.P_TRACK * W + c], ap_in[(AP.P_TRACK + 1) * W + c]
    px = gs[G_X_PREV]
    if gs[G_RUN] == 0.0:
        gs[G_RUN], gs[G_TAU], gs[G_SCALE] = 1.0, t, 1.0
    else:
        dt = t - gs[G_T_PREV]
        vtn, vte = ap_in[AP.P_FF * W + c], ap_in[(AP.P_FF + 1) * W + c]
        vtd = ap_in[(AP.P_FF + 2) * W + c]
        v2 = vtn * vtn + vte * vte + vtd * vtd
        want = 1.0
        if v2 > 1e-12 and dt > 0.0:
            inv_v = 1.0 / math.sqrt(v2)
            err = ((ap_in[AP.P_TARGET * W + c] - x) * vtn
                   + (ap_in[(AP.P_TARGET + 1) * W + c] - y) * vte
                   + (ap_in[(AP.P_TARGET + 2) * W + c] - z) * vtd) * inv_v  # fmt: skip
            vel = ((x - px) * vtn + (y - gs[G_X_PREV + 1]) * vte
                   + (z - gs[G_X_PREV + 2]) * vtd) * inv_v / dt  # fmt: skip
            want = min(max(TRACK_SCALER_MARGIN + (vel - kp * err) * inv_v, 0.0), 1.0)
        scale = gs[G_SCALE]
        scale += (want - scale) * min(dt / tc, 1.0)
        gs[G_SCALE] = scale
        k = int(gs[G_LEG])
        if gs[G_TAU] >= route[k, L.R_T] or _same_point(route, k):
            if gs[G_WAIT] != 0.0:  # at a stop: the delay starts once within the radius
                ex, ey, ez = route[k, L.R_X] - x, route[k, L.R_Y] - y, route[k, L.R_Z] - z
                if ex * ex + ey * ey + ez * ez <= radius_m * radius_m:
                    gs[G_WAIT] = 0.0
            else:
                gs[G_TAU] += dt
        else:
            tau_new = gs[G_TAU] + scale * dt
            if tau_new >= route[k, L.R_T] and k + 1 < route.shape[0] and _same_point(route, k + 1):
                ex, ey, ez = route[k, L.R_X] - x, route[k, L.R_Y] - y, route[k, L.R_Z] - z
                if ex * ex + ey * ey + ez * ez > radius_m * radius_m:
                    tau_new = route[k, L.R_T]  # arrived at a stop, the vehicle outside
                    gs[G_WAIT] = 1.0
            gs[G_TAU] = tau_new
    gs[G_T_PREV] = t
    gs[G_X_PREV], gs[G_X_PREV + 1], gs[G_X_PREV + 2] = x, y, z
    tau: float = gs[G_TAU]
    return tau


@njit
def _sample_velocity(route: np.ndarray, k: int) -> tuple[float, float, float, float]:
    """Mean velocity on the sample interval ``k - 1 -> k`` and its mid time (zero velocity
    outside the route, at the ends' times)."""
    m = route.shape[0]
    if k < 1:
        return 0.0, 0.0, 0.0, route[0, L.R_T]
    if k > m - 1:
        return 0.0, 0.0, 0.0, route[m - 1, L.R_T]
    t0, t1 = route[k - 1, L.R_T], route[k, L.R_T]
    inv = 1.0 / (t1 - t0) if t1 > t0 else 0.0
    return ((route[k, L.R_X] - route[k - 1, L.R_X]) * inv,
            (route[k, L.R_Y] - route[k - 1, L.R_Y]) * inv,
            (route[k, L.R_Z] - route[k - 1, L.R_Z]) * inv, 0.5 * (t0 + t1))  # fmt: skip


@njit
def guide_timed(route: np.ndarray, gs: np.ndarray, t: float, x: float, y: float, z: float,
                radius_m: float, ap_in: np.ndarray, c: int, W: int) -> None:  # fmt: skip
    """Guidance of lane ``c`` on a timed route (``route[:, R_T]`` finite) at time ``t`` (s).

    The setpoint moves along the legs at their times: on the leg ``k - 1 -> k`` active at the
    reference time it is interpolated linearly in time, and the leg's velocity is the
    feed-forward (``autopilot.P_FF``); the leg speed limits the correction on top of it. The
    reference time is ``t`` unless the run has a track scaler (``autopilot.P_TRACK`` > 0, an
    ArduCopter 4.x S-curve reference): then :func:`reference_clock`, which waits for a
    vehicle that lags, and at a stop until the vehicle is within ``radius_m`` of it (the
    target then rests, with zero velocity and acceleration). On an S-curve reference
    (``P_TRACK + 2`` = 1) the velocity feed-forward is interpolated between the samples' mean
    velocities and their slope is the acceleration feed-forward (``P_FF + 3..5``); elsewhere
    both stay as they were (zero acceleration). After the last time the setpoint rests at
    the last point, and the route is done once the vehicle is within ``radius_m`` of it; a
    landing is done on its leg once the vehicle is within :data:`LANDING_RADIUS_M` of the
    ground. The yaw follows the reference velocity where it is faster than
    :data:`TIMED_YAW_SPEED_M_S`, else it is held.
    """
    m = route.shape[0]
    tau = t
    if ap_in[AP.P_TRACK * W + c] > 0.0:
        tau = reference_clock(route, gs, t, x, y, z, radius_m, ap_in, c, W)
    k = int(gs[G_LEG])
    while k < m - 1 and route[k, L.R_T] <= tau:
        k += 1
    gs[G_LEG] = k
    t0, t1 = route[k - 1, L.R_T], route[k, L.R_T]
    ax, ay, az = route[k - 1, L.R_X], route[k - 1, L.R_Y], route[k - 1, L.R_Z]
    dx, dy, dz = route[k, L.R_X] - ax, route[k, L.R_Y] - ay, route[k, L.R_Z] - az
    vn = ve = vd = 0.0
    an = ae = ad = 0.0
    f = 1.0
    if tau < t1:
        inv = 1.0 / (t1 - t0)
        f = min(max((tau - t0) * inv, 0.0), 1.0)
        vn, ve, vd = dx * inv, dy * inv, dz * inv
        if ap_in[(AP.P_TRACK + 2) * W + c] != 0.0:
            # Piecewise-linear velocity through the intervals' mid times: its slope is the
            # acceleration, towards the next interval in the second half, from the last one
            # in the first half.
            mid = 0.5 * (t0 + t1)
            j = k + 1 if tau >= mid else k - 1
            wn, we, wd, wmid = _sample_velocity(route, j)
            span = wmid - mid
            if span != 0.0:
                an, ae, ad = (wn - vn) / span, (we - ve) / span, (wd - vd) / span
                off = tau - mid
                vn, ve, vd = vn + an * off, ve + ae * off, vd + ad * off
    if gs[G_WAIT] != 0.0:  # a finished S-curve waiting at a stop: the target is at rest
        vn = ve = vd = an = ae = ad = 0.0
    tx, ty, tz = ax + f * dx, ay + f * dy, az + f * dz
    if vn * vn + ve * ve > TIMED_YAW_SPEED_M_S * TIMED_YAW_SPEED_M_S:  # no hypot call
        gs[G_YAW] = math.atan2(ve, vn)
    if k == m - 1:
        ex, ey, ez = tx - x, ty - y, tz - z
        if route[k, L.R_KIND] == 3:
            # Touch-down: on the landing leg within LANDING_RADIUS_M of the ground, however
            # fast the log came down (the ground stops a vehicle; the model has no ground).
            if z >= route[k, L.R_Z] - LANDING_RADIUS_M:
                gs[G_DONE] = 1.0
        elif tau >= t1 and ex * ex + ey * ey + ez * ez <= radius_m * radius_m:
            gs[G_DONE] = 1.0
    ap_in[AP.P_TARGET * W + c], ap_in[(AP.P_TARGET + 1) * W + c] = tx, ty
    ap_in[(AP.P_TARGET + 2) * W + c] = tz
    ap_in[(AP.P_TARGET + 3) * W + c] = gs[G_YAW]
    ap_in[AP.P_SPEED * W + c] = route[k, L.R_SPEED]
    ap_in[AP.P_CAP * W + c] = 1e9
    ap_in[AP.P_FF * W + c], ap_in[(AP.P_FF + 1) * W + c] = vn, ve
    ap_in[(AP.P_FF + 2) * W + c] = vd
    ap_in[(AP.P_FF + 3) * W + c], ap_in[(AP.P_FF + 4) * W + c] = an, ae
    ap_in[(AP.P_FF + 5) * W + c] = ad
