"""ArduCopter 4.x S-curve profile of one straight leg (numpy; no kernel code).

ArduCopter's waypoint navigation (``AP_Math/SCurve.cpp``, used by ``AC_WPNav`` since 4.1)
moves the position target along each straight leg with a jerk-limited speed profile: the
jerk rises and falls as a raised cosine over ``tj`` seconds (``tj = Jm pi / (2 Sm)``, with the
snap limit ``Sm``), holds its peak ``Jm`` (WPNAV_JERK) between, the acceleration is capped at
the leg's acceleration limit (WPNAV_ACCEL, WPNAV_ACCEL_Z on the vertical), the speed at the
leg's speed (WPNAV_SPEED, _UP, _DN). Every leg is planned from rest to rest; corners come from
overlapping two legs (``engine.navigation``).

This module is written from the profile's description in ``SCurve.cpp`` (segment layout:
jerk pulse up, constant acceleration, jerk pulse down, constant speed, and the mirror image)
and re-derives its integrals. A rest-to-rest leg is sized as ``SCurve::add_segments`` sizes
it: the speed change from rest towards the speed is solved in closed form within half the
leg (``SCurve::calculate_path``, :func:`speed_change`), so a leg too short to reach its speed
reaches the highest speed that fills it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Profile", "join_profile", "kinematic_limit", "leg_profile", "snap_limit",
           "speed_change"]

#: Segment kinds: constant jerk, raised-cosine rise of |jerk|, raised-cosine fall of |jerk|.
K_CONST, K_INCR, K_DECR = 0, 1, 2


def snap_limit(jerk_m_s3: float, input_tc_s: float, angular_accel_rad_s2: float,
               gravity_m_s2: float = 9.80665) -> float:  # fmt: skip
    """Snap limit (m/s^4) as ``AC_WPNav::calc_scurve_jerk_and_snap`` sets it: the jerk over
    the attitude input time constant (ATC_INPUT_TC, floored at 0.1 s) times pi/2, capped by
    the roll/pitch angular-acceleration limit times g, then halved."""
    snap = jerk_m_s3 * math.pi / (2.0 * max(input_tc_s, 0.1))
    if angular_accel_rad_s2 > 0.0:
        snap = min(snap, angular_accel_rad_s2 * gravity_m_s2)
    return 0.5 * snap


def kinematic_limit(horizontal_m: float, down_m: float, limit_xy: float, limit_up: float,
                    limit_down: float) -> float:  # fmt: skip
    """Largest value along a 3-D direction whose horizontal part stays within ``limit_xy``
    and vertical part within ``limit_up`` (climbing, ``down_m < 0``) or ``limit_down``."""
    length = math.hypot(horizontal_m, down_m)
    if length <= 0.0:
        return 0.0
    h, z = horizontal_m / length, down_m / length
    limit = math.inf
    if h > 1e-9:
        limit = limit_xy / h
    if z < -1e-9:
        limit = min(limit, limit_up / -z)
    elif z > 1e-9:
        limit = min(limit, limit_down / z)
    return limit


@dataclass(frozen=True)
class Profile:
    """Rest-to-rest profile of a leg of ``length_m``: arrays of segments, each starting at
    ``t0`` with kind, duration, jerk parameter and the state (a, v, s) at its start."""

    length_m: float
    speed_m_s: float
    t0: NDArray[np.float64]
    dur: NDArray[np.float64]
    kind: NDArray[np.int64]
    jerk: NDArray[np.float64]
    a0: NDArray[np.float64]
    v0: NDArray[np.float64]
    s0: NDArray[np.float64]
    accel_end_s: float
    decel_start_s: float
    duration_s: float

    def at(self, t: NDArray[np.float64] | float) -> tuple[NDArray[np.float64], ...]:
        """Acceleration, speed and distance along the leg at local times ``t`` (clipped)."""
        tt = np.clip(np.asarray(t, dtype=np.float64), 0.0, self.duration_s)
        if self.duration_s <= 0.0:
            z = np.zeros_like(tt)
            return z, z, z
        i = np.clip(np.searchsorted(self.t0, tt, side="right") - 1, 0, self.t0.size - 1)
        tau = tt - self.t0[i]
        return _eval(self.kind[i], self.dur[i], self.jerk[i], self.a0[i], self.v0[i],
                     self.s0[i], tau)  # fmt: skip


def _eval(kind: NDArray[np.int64], dur: NDArray[np.float64], jm: NDArray[np.float64],
          a0: NDArray[np.float64], v0: NDArray[np.float64], s0: NDArray[np.float64],
          tau: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:  # fmt: skip
    """Closed-form integrals of the three jerk shapes (raised cosine of period 2 ``dur``)."""
    safe = np.where(dur > 0.0, dur, 1.0)
    c = safe / math.pi
    ph = tau / c
    half = 0.5 * jm
    sign = np.where(kind == K_INCR, -1.0, 1.0)  # jerk = half (1 -/+ cos)
    a_c = a0 + jm * tau
    v_c = v0 + a0 * tau + 0.5 * jm * tau**2
    s_c = s0 + v0 * tau + 0.5 * a0 * tau**2 + jm * tau**3 / 6.0
    a_r = a0 + half * (tau + sign * c * np.sin(ph))
    v_r = v0 + a0 * tau + half * (0.5 * tau**2 - sign * c * c * (np.cos(ph) - 1.0))
    s_r = (s0 + v0 * tau + 0.5 * a0 * tau**2
           + half * (tau**3 / 6.0 + sign * c * c * tau - sign * c**3 * np.sin(ph)))  # fmt: skip
    const = kind == K_CONST
    return np.where(const, a_c, a_r), np.where(const, v_c, v_r), np.where(const, s_c, s_r)


class _Builder:
    def __init__(self) -> None:
        self.rows: list[tuple[float, float, int, float, float, float, float]] = []
        self.t = self.a = self.v = self.s = 0.0

    def add(self, kind: int, dur: float, jm: float) -> None:
        if dur <= 0.0:
            return
        self.rows.append((self.t, dur, kind, jm, self.a, self.v, self.s))
        a, v, s = _eval(np.array([kind]), np.array([dur]), np.array([jm]), np.array([self.a]),
                        np.array([self.v]), np.array([self.s]), np.array([dur]))  # fmt: skip
        self.t += dur
        self.a, self.v, self.s = float(a[0]), float(v[0]), float(s[0])

    def pulses(self, jm: float, tj: float, t2: float, t4: float, sign: float) -> None:
        """A speed change (``sign`` +1 up, -1 down): jerk pulse, constant jerk ``t2``, pulse,
        constant acceleration ``t4``, and the mirror image (``SCurve::add_segments_jerk``,
        ``add_segment_const_jerk``, ``add_segments_jerk`` with the jerk negated)."""
        for kind, dur, j in ((K_INCR, tj, jm), (K_CONST, t2, jm), (K_DECR, tj, jm),
                             (K_CONST, t4, 0.0), (K_INCR, tj, -jm), (K_CONST, t2, -jm),
                             (K_DECR, tj, -jm)):  # fmt: skip
            self.add(kind, dur, sign * j)
        self.a = 0.0


def leg_profile(length_m: float, speed_m_s: float, accel_m_s2: float, jerk_m_s3: float,
                snap_m_s4: float) -> Profile:  # fmt: skip
    """Rest-to-rest S-curve over ``length_m`` (along the leg's 3-D direction, with the limits
    already resolved along it by :func:`kinematic_limit`), as ``SCurve::add_segments(L)``
    builds it: the acceleration is the speed change from rest towards ``speed_m_s`` within
    half the leg (``calculate_path(Sm, Jm, 0, Am, Vm, L / 2)``, :func:`speed_change`), the
    constant speed fills the leg (``t15 = (L - 2 P) / V``, none where the change was cut by
    the length: it then covers the half exactly), and the deceleration mirrors the
    acceleration. A zero-length leg has no segments (the firmware leaves the track empty)."""
    change = speed_change(0.0, speed_m_s, 0.5 * length_m, accel_m_s2, jerk_m_s3, snap_m_s4)
    b = _Builder()
    b.pulses(*change, 1.0)
    vp = _reached(0.0, *change)
    if vp >= speed_m_s * (1.0 - 1e-9):
        vp = speed_m_s  # the change reaches the speed (to rounding)
    b.v = vp
    accel_end = b.t
    cruise = 0.0 if vp <= 0.0 else max(0.0, (length_m - 2.0 * b.s) / vp)
    b.add(K_CONST, cruise, 0.0)
    decel_start = b.t
    b.pulses(*change, -1.0)
    return _profile(b, length_m, vp, accel_end, decel_start)


def _profile(b: _Builder, length_m: float, speed: float, accel_end: float,
             decel_start: float) -> Profile:  # fmt: skip
    rows = np.array(b.rows, dtype=np.float64).reshape(-1, 7)
    if rows.shape[0] == 0:
        rows = np.zeros((1, 7))
    return Profile(length_m=length_m, speed_m_s=speed, t0=rows[:, 0], dur=rows[:, 1],
                   kind=rows[:, 2].astype(np.int64), jerk=rows[:, 3], a0=rows[:, 4],
                   v0=rows[:, 5], s0=rows[:, 6], accel_end_s=accel_end,
                   decel_start_s=decel_start, duration_s=b.t)  # fmt: skip


def _ramp_cubic(v0: float, jerk: float, tj: float, length: float) -> float:
    """Ramp time ``u`` (>= ``tj``) of a speed change without constant acceleration that
    covers ``length`` from ``v0``: ``2 v0 u + jerk (u - tj) u^2 = length``, i.e. the cubic
    ``u^3 - tj u^2 + (2 v0 / jerk) u - length / jerk = 0``, by Cardano's formula (its largest
    real root; the cubic increases for u >= tj)."""
    b, c, d = -tj, 2.0 * v0 / jerk, -length / jerk
    p = c - b * b / 3.0
    q = 2.0 * b**3 / 27.0 - b * c / 3.0 + d
    disc = 0.25 * q * q + p**3 / 27.0
    if disc >= 0.0:
        r = math.sqrt(disc)
        w = math.cbrt(-0.5 * q + r) + math.cbrt(-0.5 * q - r)
    else:  # three real roots (p < 0): the largest
        m = 2.0 * math.sqrt(-p / 3.0)
        w = m * math.cos(math.acos(min(max(3.0 * q / (p * m), -1.0), 1.0)) / 3.0)
    return w - b / 3.0


def speed_change(v0: float, vm: float, length: float, accel: float, jerk: float,
                 snap: float) -> tuple[float, float, float, float]:  # fmt: skip
    """Peak jerk, pulse time, constant-jerk time and constant-acceleration time of the
    S-curve's speed change from ``v0`` towards ``vm`` within ``length``, in closed form as
    ``SCurve::calculate_path`` (``libraries/AP_Math/SCurve.cpp``) computes them.

    The change ramps the acceleration up to ``A`` over ``R = 2 tj + t2`` (``A = Jm (tj +
    t2)``), holds it ``t4`` and ramps it down: ``dv = A (R + t4)`` over ``D = (v0 + dv / 2)
    (2 R + t4)``. With ``tj = J pi / (2 S)`` and ``A`` the least of WPNAV_ACCEL, ``(vm - v0) /
    (2 tj)`` and ``(length - 4 v0 tj) / (4 tj^2)`` (none: no change; the firmware returns
    zeros):

    * ``A < J tj`` (one pulse already overshoots): from rest the pulse is shortened at the
      same snap (``tj`` the least of itself, ``(length pi / (8 S))^(1/4)``, ``(vm pi /
      (4 S))^(1/3)``, ``sqrt(A pi / (2 S))``); from a speed ``tj`` is kept and the jerk
      lowered to ``A / tj``. Then ``t2 = 0`` and ``t4`` as below, or 0 if one pulse pair
      already reaches ``vm`` or the length.
    * otherwise ``t2 = A / J - tj``; where ``t4 = 0`` would already pass ``vm`` or the length,
      ``A`` is lowered to the least of the root of ``A^2 / J + A tj = vm - v0`` and of the
      length's cubic (:func:`_ramp_cubic`), with ``t4 = 0``; else ``t4`` is the lesser of
      ``(vm - v0) / A - R`` and the positive root of ``(A / 2) t4^2 + (v0 + 1.5 A R) t4 +
      2 R v0 + A R^2 - length = 0``.
    """
    if min(snap, jerk, accel, vm, length) <= 0.0 or v0 >= vm:
        return 0.0, 0.0, 0.0, 0.0
    tj = jerk * math.pi / (2.0 * snap)
    a_top = min(accel, (vm - v0) / (2.0 * tj), (length - 4.0 * v0 * tj) / (4.0 * tj * tj))
    if a_top <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    jm, am, t2 = jerk, accel, 0.0
    if a_top < jerk * tj:
        if v0 == 0.0:
            tj = min(tj, (length * math.pi / (8.0 * snap)) ** 0.25,
                     (vm * math.pi / (4.0 * snap)) ** (1.0 / 3.0),
                     math.sqrt(accel * math.pi / (2.0 * snap)))  # fmt: skip
            jm = 2.0 * snap * tj / math.pi
            am = jm * tj
        else:
            am = a_top
            jm = am / tj
        if vm <= v0 + 2.0 * am * tj or length <= 4.0 * v0 * tj + 4.0 * am * tj * tj:
            return jm, tj, 0.0, 0.0
        ramp = 2.0 * tj
    else:
        u = am / jm  # tj + t2 at WPNAV_ACCEL
        ramp = tj + u
        if vm < v0 + am * ramp or length < 2.0 * v0 * ramp + am * ramp * ramp:
            # A lowered, no constant acceleration: A / J = u from A^2 / J + A tj = vm - v0,
            # i.e. u (u + tj) = (vm - v0) / J, or from the length's cubic, whichever is less.
            u_speed = 0.5 * (-tj + math.sqrt(tj * tj + 4.0 * (vm - v0) / jm))
            u_length = _ramp_cubic(v0, jm, tj, length) - tj
            return jm, tj, max(min(u, u_speed, u_length) - tj, 0.0), 0.0
        t2 = u - tj
    t4_speed = (vm - v0) / am - ramp
    half_b = v0 + 1.5 * am * ramp
    c = 2.0 * ramp * v0 + am * ramp * ramp - length
    t4_length = (-half_b + math.sqrt(max(half_b * half_b - 2.0 * am * c, 0.0))) / am
    return jm, tj, t2, max(min(t4_speed, t4_length), 0.0)


def _reached(v0: float, jm: float, tj: float, t2: float, t4: float) -> float:
    """The speed a :func:`speed_change` from ``v0`` ends at: ``v0 + A (2 tj + t2 + t4)``."""
    return v0 + jm * (tj + t2) * (2.0 * tj + t2 + t4)


def join_profile(length_m: float, speed_m_s: float, accel_m_s2: float, jerk_m_s3: float,
                 snap_m_s4: float, v_in: float, v_out: float) -> Profile:  # fmt: skip
    """The S-curve of a straight leg that starts at ``v_in`` and/or ends at ``v_out`` (0:
    from/to rest), as ``SCurve::set_origin_speed_max`` and ``set_destination_speed_max``
    rebuild a rest-to-rest track: the origin speed is capped at the rest-to-rest peak ``Vm``
    and the speed change from it to ``Vm`` fitted into half the leg (:func:`speed_change`),
    the deceleration rebuilt from rest to the speed reached over the other half; then the
    destination speed is capped at that speed and the deceleration to it fitted into half
    the leg; the constant speed stretch fills the leg. (The firmware also moves the speed
    change's start before the origin where it would not fit into half the leg;
    ``speed_change``'s length limit already keeps it within.) Where half the leg is too short
    to slow to ``v_out``, the end speed is raised to the lowest that fits (the firmware's
    path would run past the destination there), so the leg may end above ``v_out``."""
    base = leg_profile(length_m, speed_m_s, accel_m_s2, jerk_m_s3, snap_m_s4)
    if length_m <= 0.0 or (v_in <= 0.0 and v_out <= 0.0):
        return base
    half = 0.5 * length_m
    b = _Builder()
    if v_in > 0.0:
        b.v = min(v_in, base.speed_m_s)
        b.pulses(*speed_change(b.v, base.speed_m_s, half, accel_m_s2, jerk_m_s3, snap_m_s4),
                 1.0)  # fmt: skip
    else:  # the rest-to-rest acceleration
        b.pulses(*speed_change(0.0, speed_m_s, half, accel_m_s2, jerk_m_s3, snap_m_s4), 1.0)
        b.v = base.speed_m_s
    accel_end, v_c = b.t, b.v
    down = _Builder()  # the deceleration, built apart for its length
    down.v = v_c
    if v_out > 0.0:
        v_end = min(v_out, v_c)
        change = speed_change(v_end, v_c, half, accel_m_s2, jerk_m_s3, snap_m_s4)
        if _reached(v_end, *change) < v_c * (1.0 - 1e-12):
            # Half the leg is too short to slow from v_c to v_end. The firmware still runs the
            # shortened change down from v_c, which would end past the destination; here the
            # end speed is raised until the change from it reaches v_c (bisection).
            lo, hi = v_end, v_c
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                up = speed_change(mid, v_c, half, accel_m_s2, jerk_m_s3, snap_m_s4)
                if _reached(mid, *up) < v_c * (1.0 - 1e-12):
                    lo = mid
                else:
                    hi = mid
            change = speed_change(hi, v_c, half, accel_m_s2, jerk_m_s3, snap_m_s4)
        down.pulses(*change, -1.0)
    else:  # from rest to v_c over the other half, mirrored (set_origin_speed_max)
        down.pulses(*speed_change(0.0, v_c, half, accel_m_s2, jerk_m_s3, snap_m_s4), -1.0)
    cruise = 0.0 if v_c <= 0.0 else max(0.0, (length_m - b.s - down.s) / v_c)
    b.add(K_CONST, cruise, 0.0)
    decel_start = b.t
    for _t0, dur, kind, jm, _, _, _ in down.rows:
        b.add(int(kind), dur, jm)
    b.a = 0.0
    return _profile(b, length_m, v_c, accel_end, decel_start)
