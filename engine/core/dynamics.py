"""The right-hand side of the model: rigid body, fuselage, rotors, motors, energy and battery.

One function, :func:`derivatives`, evaluates every continuous state's rate in scalar locals so
that nothing is allocated per call (four calls per RK4 step).

References
----------
Jacewicz et al., "Quadrotor Model for Energy Consumption Analysis", Energies 2022, 15, 7136:
Eq. 1-8 (rigid body), 9-14 (fuselage), 15-22 (rotors), 32 (wind to body axes), 34 (motor lag),
55-60 (energy), 61-62 (battery). ``shared/model/REFERENCE.md`` restates them with the fixes used.
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit
from engine.core import layout as L
from engine.core.battery import EXHAUSTED_MARGIN_AH, open_circuit_voltage, solve_current
from engine.core.rotor import forward_flight_corrections, motor_efficiency


@njit
def derivatives(s: np.ndarray, vp: np.ndarray, omega_cmd: np.ndarray, wind_ned: np.ndarray,
                ds: np.ndarray, aux: np.ndarray) -> None:  # fmt: skip
    """Write ds/dt for the state ``s`` into ``ds`` and the reported algebraic values into ``aux``.

    Parameters
    ----------
    s : ndarray(float, ndim=1), shape (NX,)
        State, layout in :mod:`engine.core.layout`.
    vp : ndarray(float, ndim=1), shape (NV,)
        Vehicle parameters (``VehicleParams.to_array``).
    omega_cmd : ndarray(float, ndim=1), shape (4,)
        Commanded rotor speeds (rad/s), held over the step.
    wind_ned : ndarray(float, ndim=1), shape (3,)
        Wind velocity (m/s) in NED, mean plus turbulence, held over the step.
    ds : ndarray(float, ndim=1), shape (NX,)
        Output: the state derivative.
    aux : ndarray(float, ndim=1), shape (NA,)
        Output: airspeed, thrust, propulsion power, battery voltage and current, motor currents,
        battery failure flag.
    """
    u, v, w = s[L.S_U], s[L.S_V], s[L.S_W]
    p, q, r = s[L.S_P], s[L.S_Q], s[L.S_R]
    sphi, cphi = math.sin(s[L.S_PHI]), math.cos(s[L.S_PHI])
    sth, cth = math.sin(s[L.S_THETA]), math.cos(s[L.S_THETA])
    spsi, cpsi = math.sin(s[L.S_PSI]), math.cos(s[L.S_PSI])

    # Body-to-NED rotation T_V (Eq. 3), row-major.
    r11, r12, r13 = cth * cpsi, sphi * sth * cpsi - cphi * spsi, cphi * sth * cpsi + sphi * spsi
    r21, r22, r23 = cth * spsi, sphi * sth * spsi + cphi * cpsi, cphi * sth * spsi - sphi * cpsi
    r31, r32, r33 = -sth, sphi * cth, cphi * cth

    # Airspeed in body axes: wind rotated with T_V^T (Eq. 32), then Eq. 12.
    wn, we, wd = wind_ned[0], wind_ned[1], wind_ned[2]
    ua = u - (r11 * wn + r21 * we + r31 * wd)
    va = v - (r12 * wn + r22 * we + r32 * wd)
    wa = w - (r13 * wn + r23 * we + r33 * wd)
    vtot = math.sqrt(ua * ua + va * va + wa * wa)
    rho = vp[L.V_RHO]

    # Fuselage (Eq. 10-11): [cos a cos b, sin b, sin a cos b] is the airspeed unit vector, so the
    # drag q S C_D along -v_a/|v_a| is -(rho/2) S C_D |v_a| v_a (no angle needed, no 0/0 at rest).
    half_rho_v = 0.5 * rho * vtot
    drag_k = half_rho_v * vp[L.V_S_FUS] * vp[L.V_CD_FUS]
    qbar_sd = half_rho_v * vtot * vp[L.V_S_FUS] * vp[L.V_D_FUS]

    # Rotors (Eq. 16-19), X frame: 1 front-right CCW, 2 rear-right CW, 3 rear-left CCW,
    # 4 front-left CW.
    ct, cm = vp[L.V_CT], vp[L.V_CM]
    om1, om2, om3, om4 = s[L.S_OMEGA], s[L.S_OMEGA + 1], s[L.S_OMEGA + 2], s[L.S_OMEGA + 3]
    t1, t2, t3, t4 = ct * om1 * om1, ct * om2 * om2, ct * om3 * om3, ct * om4 * om4
    m1, m2, m3, m4 = cm * om1 * om1, cm * om2 * om2, cm * om3 * om3, cm * om4 * om4
    dthrust, dtorque, rdrag = 0.0, 0.0, 0.0
    if vp[L.V_CORR_ON] != 0.0:
        dthrust, dtorque, rdrag = forward_flight_corrections(vtot, vp[L.V_CORR_VMAX])
    vh = math.sqrt(ua * ua + va * va)
    fxr, fyr = 0.0, 0.0  # per-rotor drag, opposing the horizontal airspeed
    if vh > 1e-9:
        fxr, fyr = -rdrag * ua / vh, -rdrag * va / vh
    fzr_sum = -(t1 + t2 + t3 + t4) + 4.0 * dthrust

    mass = vp[L.V_MASS]
    mg = mass * vp[L.V_G]
    fx = -mg * sth - drag_k * ua + 4.0 * fxr
    fy = mg * sphi * cth - drag_k * va + 4.0 * fyr
    fz = mg * cphi * cth - drag_k * wa + fzr_sum

    a, zr = vp[L.V_ARM], vp[L.V_ZR]
    # sum r_i x F_i (Eq. 17); dT and the drag are equal on all rotors, so only their z_r
    # lever arm is left; rotor torques with the spin signs (-1)^i [0, 0, -M_i + dM].
    mx = -a * (t1 + t2 - t3 - t4) - 4.0 * zr * fyr + qbar_sd * vp[L.V_CL_FUS]
    my = a * (t1 - t2 - t3 + t4) + 4.0 * zr * fxr + qbar_sd * vp[L.V_CM_FUS]
    mz = (m1 - m2 + m3 - m4) + qbar_sd * vp[L.V_CN_FUS]

    # Translational dynamics in body axes: m (v' + w x v) = F (Eq. 5-6).
    inv_m = 1.0 / mass
    ds[L.S_U] = fx * inv_m + r * v - q * w
    ds[L.S_V] = fy * inv_m + p * w - r * u
    ds[L.S_W] = fz * inv_m + q * u - p * v

    # Rotational: J w' = M - w x (J w), J the full inertia tensor (products of inertia allowed).
    jxx, jyy, jzz = vp[L.V_IXX], vp[L.V_IYY], vp[L.V_IZZ]
    jxy, jxz, jyz = vp[L.V_IXY], vp[L.V_IXZ], vp[L.V_IYZ]
    hx = jxx * p - jxy * q - jxz * r
    hy = -jxy * p + jyy * q - jyz * r
    hz = -jxz * p - jyz * q + jzz * r
    ex = mx - (q * hz - r * hy)
    ey = my - (r * hx - p * hz)
    ez = mz - (p * hy - q * hx)
    j = L.V_JINV
    ds[L.S_P] = vp[j] * ex + vp[j + 1] * ey + vp[j + 2] * ez
    ds[L.S_Q] = vp[j + 3] * ex + vp[j + 4] * ey + vp[j + 5] * ez
    ds[L.S_R] = vp[j + 6] * ex + vp[j + 7] * ey + vp[j + 8] * ez

    # Kinematics (Eq. 1-4); cos(theta) guarded against the pitch singularity.
    ds[L.S_X] = r11 * u + r12 * v + r13 * w
    ds[L.S_Y] = r21 * u + r22 * v + r23 * w
    ds[L.S_Z] = r31 * u + r32 * v + r33 * w
    cth_safe = cth if abs(cth) > 1e-6 else (1e-6 if cth >= 0.0 else -1e-6)
    qs_rc = q * sphi + r * cphi
    ds[L.S_PHI] = p + qs_rc * sth / cth_safe
    ds[L.S_THETA] = q * cphi - r * sphi
    ds[L.S_PSI] = qs_rc / cth_safe

    # Motor lag (Eq. 34) and shaft power (Eq. 55-57).
    inv_te = 1.0 / vp[L.V_TE]
    izp, dv, kt = vp[L.V_IZP], vp[L.V_DV], vp[L.V_KT]
    e = L.V_EFF
    a0, a1, a2, a3, a4, a5 = vp[e], vp[e + 1], vp[e + 2], vp[e + 3], vp[e + 4], vp[e + 5]
    floor = vp[L.V_EFF_FLOOR]
    regen = vp[L.V_REGEN] != 0.0
    pprop = 0.0
    for i in range(4):
        om = s[L.S_OMEGA + i]
        om_dot = (omega_cmd[i] - om) * inv_te
        ds[L.S_OMEGA + i] = om_dot
        tau = izp * om_dot + (cm * om * om - dtorque) + dv * om
        aux[L.A_I1 + i] = tau / kt
        pw = tau * om / motor_efficiency(om, a0, a1, a2, a3, a4, a5, floor)
        if pw < 0.0 and not regen:
            pw = 0.0
        pprop += pw
    power = pprop + vp[L.V_P_AVIONICS]

    # Battery (Eq. 61-62): current and voltage solved together.
    it_ah = vp[L.V_IT0_AH] + s[L.S_CHARGE] * (1.0 / 3600.0)
    q_ah = vp[L.V_QAH]
    fail = 0
    if it_ah > q_ah - EXHAUSTED_MARGIN_AH:
        it_ah = q_ah - EXHAUSTED_MARGIN_AH
        fail = 1
    v0 = open_circuit_voltage(it_ah, s[L.S_IFILT], vp[L.V_E0], vp[L.V_KPOL], q_ah,
                              vp[L.V_AEXP], vp[L.V_BEXP])  # fmt: skip
    current, pfail = solve_current(power, v0, vp[L.V_RBAT])
    if fail == 0:
        fail = pfail
    ds[L.S_CHARGE] = current
    ds[L.S_IFILT] = (current - s[L.S_IFILT]) / vp[L.V_TAU_IFILT]
    ds[L.S_ENERGY] = power
    ds[L.S_EPROP] = pprop

    aux[L.A_AIRSPEED] = vtot
    aux[L.A_THRUST] = -fzr_sum
    aux[L.A_PPROP] = pprop
    aux[L.A_UBAT] = v0 - vp[L.V_RBAT] * current
    aux[L.A_IBAT] = current
    aux[L.A_BATT_FAIL] = fail
