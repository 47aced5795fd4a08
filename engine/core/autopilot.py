"""Cascaded PID autopilot and mixer (Jacewicz et al. 2022, Eq. 33, 35-51).

Discrete PID channels with clamping anti-windup and a filtered derivative, as Simulink's PID
block: the integrator stops while the output is saturated and the error would drive it further
into saturation; the derivative is ``N s / (s + N)`` discretised with backward Euler.

Cascades (outer to inner)::

    x, y  -> U_nc, V_nc (NED, vector-limited to the leg speed)
          -> Θ*_c, Φ*_c (NED tilt, ±tilt limit) -> rotated to body by Ψ (Eq. 51)
          -> P_c, Q_c  -> u2, u3
    Ψ     -> R_c (±yaw-rate limit) -> u4
    z     -> W_nc (climb / descent limits) -> u1 (+ hover trim Ω_hover / sqrt(cos Φ cos Θ))

and the mixer (Eq. 33) ``Ω_c = M [u1 u2 u3 u4]``, clamped to the motor's speed range.

Like :func:`engine.core.dynamics.derivatives`, :func:`control` runs ``W`` lanes (runs) side by
side on flat arrays, one row of ``W`` values per quantity, without branches or library calls,
so that it vectorises across runs. Its inputs are packed in two arrays (few arrays keep the
vectoriser's alias checks few): ``p``, read only, and ``m``, the memory it updates.

``p`` rows: ``P_GAINS`` + ``ch * NG + G_*`` the gain table, ``P_ACCEL`` + 0..3 the slew limits,
``P_TARGET`` + 0..3 the carrot north, east, down (m) and yaw (rad), ``P_SPEED`` the leg speed
limit (m/s), ``P_CAP`` the extra limit on the descent speed (m/s), ``P_FF`` + 0..2 the velocity
feed-forward north, east, down (m/s) of a timed route (zero otherwise): added to the position
loops' limited outputs, before the acceleration slew; ``P_FF`` + 3..5 the acceleration
feed-forward north, east, down (m/s²) of an ArduCopter S-curve reference (zero otherwise, and
then the outputs are those without it, bit for bit): the horizontal part becomes tilt added to
the velocity loops' outputs (``U' = -g Θ``, ``V' = g Φ``, small angles), within the tilt limit;
the vertical part scales the hover trim by ``sqrt(1 - a_down / g)`` (thrust ~ Ω²), as
ArduCopter's position controller adds the S-curve's acceleration to its own
(``AC_PosControl::set_pos_vel_accel``). ``P_TRACK`` + 0..2 are read by the guidance only
(``engine.core.guidance.guide_timed``): the track scaler's position gain (0: the timed route
runs on the clock), its filter time constant (s), and 1.0 where the route is an S-curve
reference whose acceleration is fed forward. ``P_DINV`` + ``ch``: each channel's
``1 / (1 + N dt)``, the backward-Euler divisor of its derivative filter, computed once per
flight by :func:`filter_reciprocals` (the controller period is fixed), so that a controller step
multiplies instead of dividing twelve times per lane.

``m`` rows: ``M_PID`` + ``ch * NM + M_*`` the PID memory, ``M_LAST`` + 0..5 the last commanded
NED velocity and body rates P, Q, R, ``M_OMEGA`` + 0..3 the output rotor speed commands.
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit
from engine.core import layout as L
from engine.core.fastmath import sincos, sincos_near_zero

TWO_PI = 2.0 * math.pi

P_GAINS = 0
P_ACCEL = L.NCHAN * L.NG
P_TARGET = P_ACCEL + 4
P_SPEED = P_TARGET + 4
P_CAP = P_SPEED + 1
P_FF = P_CAP + 1
P_TRACK = P_FF + 6
P_DINV = P_TRACK + 3
NP = P_DINV + L.NCHAN

M_PID = 0
M_LAST = L.NCHAN * L.NM
M_OMEGA = M_LAST + 6
NMEM = M_OMEGA + 4


@njit
def pid_ff(p: np.ndarray, m: np.ndarray, ch: int, err: float, ff: float, dt_s: float, c: int,
           W: int) -> float:  # fmt: skip
    """One step of PID channel ``ch`` of lane ``c`` on error ``err``, with a feed-forward
    ``ff`` added to its output inside the output limits, so that the integrator can still work
    against it and stops only when the sum saturates; updates its memory."""
    g = (P_GAINS + ch * L.NG) * W + c
    kp, ki, kd = p[g + L.G_KP * W], p[g + L.G_KI * W], p[g + L.G_KD * W]
    lo, hi, nf = p[g + L.G_LO * W], p[g + L.G_HI * W], p[g + L.G_N * W]
    k = (M_PID + ch * L.NM) * W + c
    der_mem = m[k + L.M_DER * W]
    # (der_mem + nf (err - prev)) / (1 + nf dt), the reciprocal of the divisor stored once
    # per flight (filter_reciprocals): a multiplication on the cascade's chain, not a division.
    der_new = (der_mem + nf * (err - m[k + L.M_PREV * W])) * p[(P_DINV + ch) * W + c]
    der = der_new if kd != 0.0 else 0.0
    # The filter's memory is written unconditionally: with kd = 0 its value is never used (der
    # is 0), so the outputs are those of holding it. A store of "new if c else the value
    # loaded from there" is a conditional store to LLVM, which the vectoriser makes a masked
    # store (vmaskmovpd, slow on this CPU: 24 of them per 4 lanes made control 20 % slower).
    m[k + L.M_DER * W] = der_new
    m[k + L.M_PREV * W] = err
    integ = m[k + L.M_INT * W]
    raw = kp * err + integ + kd * der + ff
    out: float = min(max(raw, lo), hi)
    step = ki * err * dt_s
    # Clamping anti-windup: integrate unless saturated and the step pushes further out. The
    # step times 1.0 or 0.0 rather than a select of "integ + step" and "integ" (a conditional
    # store, above): integ + 0 * step is integ exactly (up to the sign of a zero integrator).
    windup = 1.0 if (out == raw or step * (raw - out) < 0.0) else 0.0
    m[k + L.M_INT * W] = integ + step * windup
    return out


@njit
def filter_reciprocals(p: np.ndarray, dt_s: float, W: int) -> None:
    """Write ``1 / (1 + N dt_s)`` of every channel's derivative filter into the ``P_DINV``
    rows of ``p`` (after the gains, before the first :func:`control` at period ``dt_s``)."""
    for ch in range(L.NCHAN):
        for c in range(W):
            nf = p[(P_GAINS + ch * L.NG + L.G_N) * W + c]
            p[(P_DINV + ch) * W + c] = 1.0 / (1.0 + nf * dt_s)


@njit
def pid(p: np.ndarray, m: np.ndarray, ch: int, err: float, dt_s: float, c: int,
        W: int) -> float:  # fmt: skip
    """One step of PID channel ``ch`` of lane ``c`` on error ``err``; updates its memory
    (:func:`pid_ff` without a feed-forward: with ``nsz`` the ``+ 0.0`` folds away)."""
    return pid_ff(p, m, ch, err, 0.0, dt_s, c, W)


@njit
def _slew(value: float, m: np.ndarray, i: int, max_step: float, c: int, W: int) -> float:
    """``value`` moved at most ``max_step`` from the last command ``M_LAST + i``, stored."""
    j = (M_LAST + i) * W + c
    out: float = min(max(value, m[j] - max_step), m[j] + max_step)
    m[j] = out
    return out


@njit
def _shape(rate: float, err: float, m: np.ndarray, i: int, accel: float, dt_s: float, c: int,
           W: int) -> float:  # fmt: skip
    """Rate command limited to what can still stop within ``err`` at ``accel``, then slewed.

    ``|rate| <= sqrt(2 accel |err|)`` keeps a loop from overshooting when the acceleration of
    its command is limited (ArduPilot's sqrt controller shapes its commands alike). Used for the
    angle loops and for the vertical speed.
    """
    stop = math.sqrt(2.0 * accel * abs(err))
    rate = min(max(rate, -stop), stop)
    return _slew(rate, m, i, accel * dt_s, c, W)


@njit
def wrap_pi(angle: float) -> float:
    """Angle wrapped to [-pi, pi) (no library call)."""
    # np.floor gives a float; math.floor an int64, a conversion each way that AVX2 cannot
    # do 4-wide (no packed double <-> int64 instruction), so the lane loop went scalar there.
    wrapped: float = angle - TWO_PI * np.floor((angle + math.pi) * (1.0 / TWO_PI))
    return wrapped


@njit
def control(s: np.ndarray, vp: np.ndarray, p: np.ndarray, m: np.ndarray, dt_s: float,
            W: int) -> None:  # fmt: skip
    """Run every channel of every lane once; the rotor speed commands go to ``M_OMEGA`` rows.

    Parameters
    ----------
    s : ndarray(float, ndim=1), shape (NX * W,)
        Current states.
    vp : ndarray(float, ndim=1), shape (NV * W,)
        Vehicle parameters: the hover trim and range of the rotor speed (rad/s).
    p : ndarray(float, ndim=1), shape (NP * W,)
        Inputs (module docstring): PID gains, output limits and derivative filter per channel,
        whose output limits carry the flight envelope (tilt in the U, V rows, roll and pitch
        rate in the Φ, Θ rows, yaw rate in the Ψ row, climb and descent speed in the z row);
        slew limits of the commands (horizontal and vertical acceleration (m/s²), roll/pitch
        and yaw angular acceleration (rad/s²), as ArduCopter's WPNAV_ACCEL, WPNAV_ACCEL_Z,
        ATC_ACCEL_R/P_MAX and ATC_ACCEL_Y_MAX: a step in a command becomes a ramp); the target;
        the leg speed; the descent cap (the final landing speed near the ground).
    m : ndarray(float, ndim=1), shape (NMEM * W,)
        Memory, updated in place, and the output commands.
    dt_s : float
        Controller period (s).
    W : int
        Lanes.
    """
    for c in range(W):
        phi, theta, psi = s[L.S_PHI * W + c], s[L.S_THETA * W + c], s[L.S_PSI * W + c]
        if W == 1:  # a single flight's scalar code: the branch near zero
            sphi, cphi = sincos_near_zero(phi)
            sth, cth = sincos_near_zero(theta)
            spsi, cpsi = sincos_near_zero(psi)
        else:  # lanes: branch-free, vectorised
            sphi, cphi = sincos(phi)
            sth, cth = sincos(theta)
            spsi, cpsi = sincos(psi)
        u, v, w = s[L.S_U * W + c], s[L.S_V * W + c], s[L.S_W * W + c]
        x, y, z = s[L.S_X * W + c], s[L.S_Y * W + c], s[L.S_Z * W + c]
        vn = (
            cth * cpsi * u
            + (sphi * sth * cpsi - cphi * spsi) * v
            + (cphi * sth * cpsi + sphi * spsi) * w
        )
        ve = (
            cth * spsi * u
            + (sphi * sth * spsi + cphi * cpsi) * v
            + (cphi * sth * spsi - sphi * cpsi) * w
        )
        vd = -sth * u + sphi * cth * v + cphi * cth * w
        tx, ty = p[P_TARGET * W + c], p[(P_TARGET + 1) * W + c]
        tz, tpsi = p[(P_TARGET + 2) * W + c], p[(P_TARGET + 3) * W + c]
        acc_h, acc_v = p[P_ACCEL * W + c], p[(P_ACCEL + 1) * W + c]
        acc_rp, acc_y = p[(P_ACCEL + 2) * W + c], p[(P_ACCEL + 3) * W + c]

        # Position -> NED velocity, limited as a vector so the direction is kept (Eq. 47-50).
        dx, dy = tx - x, ty - y
        unc = pid(p, m, L.C_X, dx, dt_s, c, W)
        vnc = pid(p, m, L.C_Y, dy, dt_s, c, W)
        # Never faster than the leg speed, nor than what can still stop at the carrot (sqrt).
        vmax = min(p[P_SPEED * W + c], math.sqrt(2.0 * acc_h * math.sqrt(dx * dx + dy * dy)))
        vnorm = math.sqrt(unc * unc + vnc * vnc)
        scale = vmax / vnorm if vnorm > vmax else 1.0
        unc = unc * scale + p[P_FF * W + c]
        vnc = vnc * scale + p[(P_FF + 1) * W + c]
        last_n, last_e = m[M_LAST * W + c], m[(M_LAST + 1) * W + c]
        dun, dvn = unc - last_n, vnc - last_e
        dnorm = math.sqrt(dun * dun + dvn * dvn)
        dmax = acc_h * dt_s
        slewed = dnorm > dmax
        unc = last_n + dun * dmax / dnorm if slewed else unc
        vnc = last_e + dvn * dmax / dnorm if slewed else vnc
        m[M_LAST * W + c], m[(M_LAST + 1) * W + c] = unc, vnc
        # NED velocity -> NED tilt (Eq. 43-46), then to body axes by the yaw (Eq. 51).
        # The acceleration feed-forward as tilt (zero but on S-curve references).
        g_inv = 1.0 / vp[L.V_G * W + c]
        th_star = pid_ff(p, m, L.C_U, unc - vn, -p[(P_FF + 3) * W + c] * g_inv, dt_s, c, W)
        ph_star = pid_ff(p, m, L.C_V, vnc - ve, p[(P_FF + 4) * W + c] * g_inv, dt_s, c, W)
        theta_c = cpsi * th_star - spsi * ph_star
        phi_c = spsi * th_star + cpsi * ph_star
        # Attitude -> body rate -> u2, u3 (Eq. 37-40).
        e_phi, e_theta = phi_c - phi, theta_c - theta
        p_c = _shape(pid(p, m, L.C_PHI, e_phi, dt_s, c, W), e_phi, m, 3, acc_rp, dt_s, c, W)
        q_c = _shape(pid(p, m, L.C_THETA, e_theta, dt_s, c, W), e_theta, m, 4, acc_rp, dt_s,
                     c, W)  # fmt: skip
        u2 = pid(p, m, L.C_P, p_c - s[L.S_P * W + c], dt_s, c, W)
        u3 = pid(p, m, L.C_Q, q_c - s[L.S_Q * W + c], dt_s, c, W)
        # Yaw -> yaw rate -> u4 (Eq. 41-42), the error wrapped to the short way round.
        yaw_err = wrap_pi(tpsi - psi)
        r_c = _shape(pid(p, m, L.C_PSI, yaw_err, dt_s, c, W), yaw_err, m, 5, acc_y, dt_s, c, W)
        u4 = pid(p, m, L.C_R, r_c - s[L.S_R * W + c], dt_s, c, W)
        # Altitude -> vertical speed (NED, down positive) -> u1 (Eq. 35-36).
        z_err = tz - z
        w_c = min(pid(p, m, L.C_Z, z_err, dt_s, c, W), p[P_CAP * W + c])
        # _shape with the feed-forward added between its stop limit and its slew.
        stop_z = math.sqrt(2.0 * acc_v * abs(z_err))
        w_c = min(max(w_c, -stop_z), stop_z) + p[(P_FF + 2) * W + c]
        w_c = _slew(w_c, m, 2, acc_v * dt_s, c, W)
        tiltcos = max(cphi * cth, 0.5)
        u1 = vp[L.V_OMEGA_HOVER * W + c] / math.sqrt(tiltcos)
        u1 *= math.sqrt(max(1.0 - p[(P_FF + 5) * W + c] * g_inv, 0.1))  # 1.0 without it
        u1 += pid(p, m, L.C_W, w_c - vd, dt_s, c, W)

        # Mixer (Eq. 33).
        lo, hi = vp[L.V_OMEGA_MIN * W + c], vp[L.V_OMEGA_MAX * W + c]
        m[M_OMEGA * W + c] = min(max(u1 + u2 + u3 + u4, lo), hi)
        m[(M_OMEGA + 1) * W + c] = min(max(u1 + u2 - u3 - u4, lo), hi)
        m[(M_OMEGA + 2) * W + c] = min(max(u1 - u2 - u3 + u4, lo), hi)
        m[(M_OMEGA + 3) * W + c] = min(max(u1 - u2 + u3 - u4, lo), hi)
