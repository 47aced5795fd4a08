"""The right-hand side of the model: rigid body, fuselage, rotors, motors, energy and battery.

One function, :func:`derivatives`, evaluates every continuous state's rate in scalar locals so
that nothing is allocated per call (four calls per RK4 step), for many runs side by side.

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
from engine.core.fastmath import fma, sincos, sincos_near_zero
from engine.core.rotor import forward_flight_corrections, motor_efficiency

#: Rows of :func:`derivatives`'s ``trig`` scratch: sin and cos of roll, pitch and yaw.
NTRIG = 6


@njit
def derivatives(s: np.ndarray, vp: np.ndarray, cmd: np.ndarray, out: np.ndarray, trig: np.ndarray,
                W: int) -> None:  # fmt: skip
    """Write ds/dt and the reported algebraic values of ``W`` runs flown side by side.

    Arrays are flat, one row of ``W`` lanes per quantity (element ``row * W + lane``). The loop
    over lanes has no branches and no library calls (selects, :mod:`engine.core.fastmath`); with
    ``W`` a compile-time literal of 16 or more, LLVM vectorises it across the runs. ``W = 1`` is
    a single flight.

    Parameters
    ----------
    s : ndarray(float, ndim=1), shape (NX * W,)
        States, layout in :mod:`engine.core.layout`.
    vp : ndarray(float, ndim=1), shape (NV * W,)
        Vehicle parameters (``VehicleParams.to_array``), one row per parameter.
    cmd : ndarray(float, ndim=1), shape (7 * W,)
        Inputs held over the step: commanded rotor speeds (rad/s) in rows 0-3, and the wind
        velocity in NED (m/s), mean plus turbulence, in rows 4-6.
    out : ndarray(float, ndim=1), shape ((NX + NA) * W,)
        Output: the state derivatives in rows 0 .. NX-1, then the auxiliary values (airspeed,
        thrust, propulsion power, battery voltage and current, motor currents, battery failure
        flag) in rows NX .. NX+NA-1 (``layout.A_*``).
    trig : ndarray(float, ndim=1), shape (NTRIG * W,)
        Scratch for the lanes' sines and cosines of roll, pitch and yaw (unused with W = 1).
    W : int
        Number of lanes.

    With lanes, the three ``sincos`` run in a loop of their own before the main one, which
    reads them back: the same numbers, and the main loop, which holds ~230 values on the
    stack, no longer carries the polynomials' constants and temporaries (per evaluation and
    lane 29.6 -> 26.9 ns, docs/performance.md 2e).
    """
    if W != 1:
        for c in range(W):
            sphi, cphi = sincos(s[L.S_PHI * W + c])
            sth, cth = sincos(s[L.S_THETA * W + c])
            spsi, cpsi = sincos(s[L.S_PSI * W + c])
            trig[c], trig[W + c], trig[2 * W + c] = sphi, cphi, sth
            trig[3 * W + c], trig[4 * W + c], trig[5 * W + c] = cth, spsi, cpsi
    for c in range(W):
        u, v, w = s[L.S_U * W + c], s[L.S_V * W + c], s[L.S_W * W + c]
        p, q, r = s[L.S_P * W + c], s[L.S_Q * W + c], s[L.S_R * W + c]
        if W == 1:  # a single flight
            sphi, cphi = sincos_near_zero(s[L.S_PHI])
            sth, cth = sincos_near_zero(s[L.S_THETA])
            spsi, cpsi = sincos_near_zero(s[L.S_PSI])
        else:  # lanes: from the loop above (the loop vectoriser widened its polynomials)
            sphi, cphi, sth, cth = trig[c], trig[W + c], trig[2 * W + c], trig[3 * W + c]
            spsi, cpsi = trig[4 * W + c], trig[5 * W + c]

        # Body-to-NED rotation T_V (Eq. 3), row-major.
        # Sums of products as fma (engine.core.fastmath): one rounding, the same in both paths.
        ss, cs = sphi * sth, cphi * sth
        r11, r12 = cth * cpsi, fma(ss, cpsi, -(cphi * spsi))
        r13 = fma(cs, cpsi, sphi * spsi)
        r21, r22 = cth * spsi, fma(ss, spsi, cphi * cpsi)
        r23 = fma(cs, spsi, -(sphi * cpsi))
        r31, r32, r33 = -sth, sphi * cth, cphi * cth

        # Airspeed in body axes: wind rotated with T_V^T (Eq. 32), then Eq. 12.
        wn, we, wd = cmd[(4 + 0) * W + c], cmd[(4 + 1) * W + c], cmd[(4 + 2) * W + c]
        ua = u - fma(r11, wn, fma(r21, we, r31 * wd))
        va = v - fma(r12, wn, fma(r22, we, r32 * wd))
        wa = w - fma(r13, wn, fma(r23, we, r33 * wd))
        vh2 = fma(ua, ua, va * va)
        vtot = math.sqrt(fma(wa, wa, vh2))
        rho = vp[L.V_RHO * W + c]

        # Fuselage (Eq. 10-11): [cos a cos b, sin b, sin a cos b] is the airspeed unit vector, so
        # the drag q S C_D along -v_a/|v_a| is -(rho/2) S C_D |v_a| v_a (no angle, no 0/0).
        half_rho_v = 0.5 * rho * vtot
        drag_k = half_rho_v * vp[L.V_S_FUS * W + c] * vp[L.V_CD_FUS * W + c]
        qbar_sd = half_rho_v * vtot * vp[L.V_S_FUS * W + c] * vp[L.V_D_FUS * W + c]

        # Rotors (Eq. 16-19), X frame: 1 front-right CCW, 2 rear-right CW, 3 rear-left CCW,
        # 4 front-left CW.
        ct, cm = vp[L.V_CT * W + c], vp[L.V_CM * W + c]
        om1, om2 = s[L.S_OMEGA * W + c], s[(L.S_OMEGA + 1) * W + c]
        om3, om4 = s[(L.S_OMEGA + 2) * W + c], s[(L.S_OMEGA + 3) * W + c]
        t1, t2, t3, t4 = ct * om1 * om1, ct * om2 * om2, ct * om3 * om3, ct * om4 * om4
        m1, m2, m3, m4 = cm * om1 * om1, cm * om2 * om2, cm * om3 * om3, cm * om4 * om4
        dthrust, dtorque, rdrag = forward_flight_corrections(vtot, vp[L.V_CORR_VMAX * W + c])
        corr = 1.0 if vp[L.V_CORR_ON * W + c] != 0.0 else 0.0
        dthrust, dtorque, rdrag = corr * dthrust, corr * dtorque, corr * rdrag
        vh = math.sqrt(vh2)
        # Per-rotor drag, opposing the horizontal airspeed (none below 1e-9 m/s).
        drag_per_vh = -rdrag / vh if vh > 1e-9 else 0.0
        fxr, fyr = drag_per_vh * ua, drag_per_vh * va
        fzr_sum = -(t1 + t2 + t3 + t4) + 4.0 * dthrust

        mass = vp[L.V_MASS * W + c]
        mg = mass * vp[L.V_G * W + c]
        fx = fma(-mg, sth, fma(-drag_k, ua, 4.0 * fxr))
        fy = fma(mg, r32, fma(-drag_k, va, 4.0 * fyr))
        fz = fma(mg, r33, fma(-drag_k, wa, fzr_sum))

        a, zr = vp[L.V_ARM * W + c], vp[L.V_ZR * W + c]
        # sum r_i x F_i (Eq. 17); dT and the drag are equal on all rotors, so only their z_r
        # lever arm is left; rotor torques with the spin signs (-1)^i [0, 0, -M_i + dM].
        zr4 = 4.0 * zr
        mx = fma(qbar_sd, vp[L.V_CL_FUS * W + c], fma(-a, t1 + t2 - t3 - t4, -zr4 * fyr))
        my = fma(qbar_sd, vp[L.V_CM_FUS * W + c], fma(a, t1 - t2 - t3 + t4, zr4 * fxr))
        mz = fma(qbar_sd, vp[L.V_CN_FUS * W + c], m1 - m2 + m3 - m4)

        # Translational dynamics in body axes: m (v' + w x v) = F (Eq. 5-6).
        inv_m = vp[L.V_INV_MASS * W + c]
        out[L.S_U * W + c] = fma(fx, inv_m, fma(r, v, -(q * w)))
        out[L.S_V * W + c] = fma(fy, inv_m, fma(p, w, -(r * u)))
        out[L.S_W * W + c] = fma(fz, inv_m, fma(q, u, -(p * v)))

        # Rotational: J w' = M - w x (J w), J the full inertia tensor (products allowed).
        jxx, jyy, jzz = vp[L.V_IXX * W + c], vp[L.V_IYY * W + c], vp[L.V_IZZ * W + c]
        jxy, jxz, jyz = vp[L.V_IXY * W + c], vp[L.V_IXZ * W + c], vp[L.V_IYZ * W + c]
        hx = fma(jxx, p, -fma(jxy, q, jxz * r))
        hy = fma(jyy, q, -fma(jxy, p, jyz * r))
        hz = fma(jzz, r, -fma(jxz, p, jyz * q))
        ex = mx - fma(q, hz, -(r * hy))
        ey = my - fma(r, hx, -(p * hz))
        ez = mz - fma(p, hy, -(q * hx))
        j = L.V_JINV * W + c  # J^-1, row-major
        out[L.S_P * W + c] = fma(vp[j], ex, fma(vp[j + W], ey, vp[j + 2 * W] * ez))
        out[L.S_Q * W + c] = fma(vp[j + 3 * W], ex, fma(vp[j + 4 * W], ey, vp[j + 5 * W] * ez))
        out[L.S_R * W + c] = fma(vp[j + 6 * W], ex, fma(vp[j + 7 * W], ey, vp[j + 8 * W] * ez))

        # Kinematics (Eq. 1-4); cos(theta) guarded against the pitch singularity.
        out[L.S_X * W + c] = fma(r11, u, fma(r12, v, r13 * w))
        out[L.S_Y * W + c] = fma(r21, u, fma(r22, v, r23 * w))
        out[L.S_Z * W + c] = fma(r31, u, fma(r32, v, r33 * w))
        cth_safe = cth if abs(cth) > 1e-6 else (1e-6 if cth >= 0.0 else -1e-6)
        inv_cth = 1.0 / cth_safe
        qs_rc = fma(q, sphi, r * cphi)
        out[L.S_PHI * W + c] = fma(qs_rc * sth, inv_cth, p)
        out[L.S_THETA * W + c] = fma(q, cphi, -(r * sphi))
        out[L.S_PSI * W + c] = qs_rc * inv_cth

        # Motor lag (Eq. 34) and shaft power (Eq. 55-57).
        inv_te = vp[L.V_INV_TE * W + c]
        izp, dv, inv_kt = vp[L.V_IZP * W + c], vp[L.V_DV * W + c], vp[L.V_INV_KT * W + c]
        e = L.V_EFF
        a0, a1, a2 = vp[e * W + c], vp[(e + 1) * W + c], vp[(e + 2) * W + c]
        a3, a4, a5 = vp[(e + 3) * W + c], vp[(e + 4) * W + c], vp[(e + 5) * W + c]
        floor = vp[L.V_EFF_FLOOR * W + c]
        regen = vp[L.V_REGEN * W + c] != 0.0
        pprop = 0.0
        for i in range(4):
            om = s[(L.S_OMEGA + i) * W + c]
            om_dot = (cmd[i * W + c] - om) * inv_te
            out[(L.S_OMEGA + i) * W + c] = om_dot
            tau = fma(izp, om_dot, fma(dv, om, fma(cm * om, om, -dtorque)))
            out[(L.NX + L.A_I1 + i) * W + c] = tau * inv_kt
            pw = tau * om / motor_efficiency(om, a0, a1, a2, a3, a4, a5, floor)
            pprop += pw if (pw >= 0.0 or regen) else 0.0
        power = pprop + vp[L.V_P_AVIONICS * W + c]

        # Battery (Eq. 61-62): current and voltage solved together.
        it_ah = fma(s[L.S_CHARGE * W + c], 1.0 / 3600.0, vp[L.V_IT0_AH * W + c])
        q_ah = vp[L.V_QAH * W + c]
        exhausted = it_ah > q_ah - EXHAUSTED_MARGIN_AH
        it_ah = q_ah - EXHAUSTED_MARGIN_AH if exhausted else it_ah
        v0 = open_circuit_voltage(it_ah, s[L.S_IFILT * W + c], vp[L.V_E0 * W + c],
                                  vp[L.V_KPOL * W + c], q_ah, vp[L.V_AEXP * W + c],
                                  vp[L.V_BEXP * W + c])  # fmt: skip
        # Flown past the battery's end (V_BATT_ENDS = 0): the no-load voltage held at a floor,
        # instead of falling towards minus infinity as it -> Q.
        v0 = max(v0, vp[L.V_V0_FLOOR * W + c])
        r_bat = vp[L.V_RBAT * W + c]
        current, pfail = solve_current(power, v0, r_bat)
        out[L.S_CHARGE * W + c] = current
        out[L.S_IFILT * W + c] = (current - s[L.S_IFILT * W + c]) / vp[L.V_TAU_IFILT * W + c]
        out[L.S_ENERGY * W + c] = power
        out[L.S_EPROP * W + c] = pprop

        out[(L.NX + L.A_AIRSPEED) * W + c] = vtot
        out[(L.NX + L.A_THRUST) * W + c] = -fzr_sum
        out[(L.NX + L.A_PPROP) * W + c] = pprop
        out[(L.NX + L.A_UBAT) * W + c] = fma(-r_bat, current, v0)
        out[(L.NX + L.A_IBAT) * W + c] = current
        out[(L.NX + L.A_BATT_FAIL) * W + c] = 1.0 if exhausted else pfail
