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
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit
from engine.core import layout as L

TWO_PI = 2.0 * math.pi


@njit
def pid(gains: np.ndarray, mem: np.ndarray, ch: int, err: float, dt_s: float) -> float:
    """One step of PID channel ``ch`` on error ``err``; updates its memory, returns the output."""
    kp, ki, kd = gains[ch, L.G_KP], gains[ch, L.G_KI], gains[ch, L.G_KD]
    lo, hi, nf = gains[ch, L.G_LO], gains[ch, L.G_HI], gains[ch, L.G_N]
    der = 0.0
    if kd != 0.0:
        der = (mem[ch, L.M_DER] + nf * (err - mem[ch, L.M_PREV])) / (1.0 + nf * dt_s)
        mem[ch, L.M_DER] = der
    mem[ch, L.M_PREV] = err
    integ = mem[ch, L.M_INT]
    raw = kp * err + integ + kd * der
    out: float = min(max(raw, lo), hi)
    step = ki * err * dt_s
    # Clamping anti-windup: integrate unless saturated and the step pushes further out.
    if out == raw or step * (raw - out) < 0.0:
        mem[ch, L.M_INT] = integ + step
    return out


@njit
def _slew(value: float, cmd: np.ndarray, i: int, max_step: float) -> float:
    """``value`` moved at most ``max_step`` away from the last command ``cmd[i]``, stored."""
    out: float = min(max(value, cmd[i] - max_step), cmd[i] + max_step)
    cmd[i] = out
    return out


@njit
def _shape(rate: float, err: float, cmd: np.ndarray, i: int, accel: float, dt_s: float) -> float:
    """Rate command limited to what can still stop within ``err`` at ``accel``, then slewed.

    ``|rate| <= sqrt(2 accel |err|)`` keeps a loop from overshooting when the acceleration of
    its command is limited (ArduPilot's sqrt controller shapes its commands alike). Used for the
    angle loops and for the vertical speed.
    """
    stop = math.sqrt(2.0 * accel * abs(err))
    rate = min(max(rate, -stop), stop)
    return _slew(rate, cmd, i, accel * dt_s)


@njit
def wrap_pi(angle: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle + math.pi) % TWO_PI - math.pi


@njit
def control(s: np.ndarray, target: np.ndarray, speed_m_s: float, gains: np.ndarray,
            mem: np.ndarray, cmd: np.ndarray, accel: np.ndarray, descent_cap_m_s: float,
            omega_hover: float,
            omega_min: float, omega_max: float, dt_s: float,
            omega_cmd: np.ndarray) -> None:  # fmt: skip
    """Run every channel once and write the commanded rotor speeds into ``omega_cmd``.

    Parameters
    ----------
    s : ndarray(float, ndim=1), shape (NX,)
        Current state.
    target : ndarray(float, ndim=1), shape (4,)
        Carrot north, east, down (m) and commanded yaw (rad).
    speed_m_s : float
        Horizontal speed limit of the active leg (m/s).
    gains : ndarray(float, ndim=2), shape (NCHAN, NG)
        PID gains, output limits and derivative filter per channel. The output limits carry
        the flight envelope: tilt (U, V rows), roll and pitch rate (Φ, Θ rows), yaw rate
        (Ψ row), climb and descent speed (z row).
    mem : ndarray(float, ndim=2), shape (NCHAN, NM)
        PID memory, updated in place.
    cmd : ndarray(float, ndim=1), shape (6,)
        Last commanded NED velocity and body rates P, Q, R, updated in place.
    accel : ndarray(float, ndim=1), shape (4,)
        Slew limits of those commands: horizontal and vertical acceleration (m/s²), roll/pitch
        and yaw angular acceleration (rad/s²), as ArduCopter's WPNAV_ACCEL, WPNAV_ACCEL_Z,
        ATC_ACCEL_R/P_MAX and ATC_ACCEL_Y_MAX: a step in a command becomes a ramp.
    descent_cap_m_s : float
        Extra limit on the descent speed (the final landing speed near the ground).
    omega_hover, omega_min, omega_max : float
        Trim and range of the rotor speed (rad/s).
    dt_s : float
        Controller period (s).
    omega_cmd : ndarray(float, ndim=1), shape (4,)
        Output.
    """
    phi, theta, psi = s[L.S_PHI], s[L.S_THETA], s[L.S_PSI]
    sphi, cphi = math.sin(phi), math.cos(phi)
    sth, cth = math.sin(theta), math.cos(theta)
    spsi, cpsi = math.sin(psi), math.cos(psi)
    u, v, w = s[L.S_U], s[L.S_V], s[L.S_W]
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

    # Position -> NED velocity, limited as a vector so the direction is kept (Eq. 47-50).
    unc = pid(gains, mem, L.C_X, target[0] - s[L.S_X], dt_s)
    vnc = pid(gains, mem, L.C_Y, target[1] - s[L.S_Y], dt_s)
    # Never faster than the leg speed, nor than what can still stop at the carrot (sqrt law).
    dx, dy = target[0] - s[L.S_X], target[1] - s[L.S_Y]
    vmax = min(speed_m_s, math.sqrt(2.0 * accel[0] * math.sqrt(dx * dx + dy * dy)))
    vnorm = math.sqrt(unc * unc + vnc * vnc)
    if vnorm > vmax:
        scale = vmax / vnorm
        unc *= scale
        vnc *= scale
    dun, dvn = unc - cmd[0], vnc - cmd[1]
    dnorm = math.sqrt(dun * dun + dvn * dvn)
    dmax = accel[0] * dt_s
    if dnorm > dmax:
        unc = cmd[0] + dun * dmax / dnorm
        vnc = cmd[1] + dvn * dmax / dnorm
    cmd[0], cmd[1] = unc, vnc
    # NED velocity -> NED tilt (Eq. 43-46), then to body axes by the yaw (Eq. 51).
    th_star = pid(gains, mem, L.C_U, unc - vn, dt_s)
    ph_star = pid(gains, mem, L.C_V, vnc - ve, dt_s)
    theta_c = cpsi * th_star - spsi * ph_star
    phi_c = spsi * th_star + cpsi * ph_star
    # Attitude -> body rate -> u2, u3 (Eq. 37-40).
    p_c = _shape(pid(gains, mem, L.C_PHI, phi_c - phi, dt_s), phi_c - phi, cmd, 3, accel[2], dt_s)
    q_c = _shape(pid(gains, mem, L.C_THETA, theta_c - theta, dt_s), theta_c - theta, cmd, 4,
                 accel[2], dt_s)  # fmt: skip
    u2 = pid(gains, mem, L.C_P, p_c - s[L.S_P], dt_s)
    u3 = pid(gains, mem, L.C_Q, q_c - s[L.S_Q], dt_s)
    # Yaw -> yaw rate -> u4 (Eq. 41-42), the error wrapped to the short way round.
    yaw_err = wrap_pi(target[3] - psi)
    r_c = _shape(pid(gains, mem, L.C_PSI, yaw_err, dt_s), yaw_err, cmd, 5, accel[3], dt_s)
    u4 = pid(gains, mem, L.C_R, r_c - s[L.S_R], dt_s)
    # Altitude -> vertical speed (NED, down positive) -> u1 (Eq. 35-36).
    z_err = target[2] - s[L.S_Z]
    w_c = min(pid(gains, mem, L.C_Z, z_err, dt_s), descent_cap_m_s)
    w_c = _shape(w_c, z_err, cmd, 2, accel[1], dt_s)
    tiltcos = max(cphi * cth, 0.5)
    u1 = omega_hover / math.sqrt(tiltcos) + pid(gains, mem, L.C_W, w_c - vd, dt_s)

    # Mixer (Eq. 33).
    omega_cmd[0] = min(max(u1 + u2 + u3 + u4, omega_min), omega_max)
    omega_cmd[1] = min(max(u1 + u2 - u3 - u4, omega_min), omega_max)
    omega_cmd[2] = min(max(u1 - u2 - u3 + u4, omega_min), omega_max)
    omega_cmd[3] = min(max(u1 - u2 + u3 - u4, omega_min), omega_max)
