"""Hover power and hover endurance from the model (issue 11: the margin in minutes of hover).

:func:`hover_power` evaluates the flight model's derivative function at the trimmed hover in
still air (rotors steady at the hover speed), so the power is the model's own, not a formula.
:func:`hover_discharge` drains the pack model at that constant power, with the same battery
equations as the flight kernel (:mod:`engine.core.battery`), until a state of charge, the
cut-off voltage, an exhausted charge or the pack's maximum power is reached.
"""

from __future__ import annotations

import numpy as np

from engine._jit import njit
from engine.core import layout as L
from engine.core.battery import EXHAUSTED_MARGIN_AH, open_circuit_voltage, solve_current
from engine.core.dynamics import NTRIG, derivatives

#: Why :func:`hover_discharge` stopped.
END_SOC, END_CUTOFF, END_EMPTY, END_POWER, END_TIME = 0, 1, 2, 3, 4


@njit
def hover_power(vp: np.ndarray) -> float:
    """Electrical power (W, propulsion + avionics) of a steady hover in still air.

    ``vp`` is one vehicle's parameter vector (``VehicleParams.to_array``).
    """
    s = np.zeros(L.NX)
    cmd = np.zeros(7)
    om = vp[L.V_OMEGA_HOVER]
    for i in range(4):
        s[L.S_OMEGA + i] = om
        cmd[i] = om
    out = np.zeros(L.NX + L.NA)
    derivatives(s, vp, cmd, out, np.zeros(NTRIG), 1)
    return float(out[L.S_ENERGY])


@njit
def hover_discharge(vp: np.ndarray, power_w: float, it0_ah: float, stop_it_ah: float,
                    dt_s: float, t_max_s: float) -> tuple[float, float, int]:  # fmt: skip
    """Hover at ``power_w`` from ``it0_ah`` drawn until ``stop_it_ah`` is drawn or the pack ends.

    The filtered current I* starts at the steady current (a pack already carrying the hover
    load). Integration: the drawn charge by the trapezoidal rule over steps of ``dt_s``.

    Returns
    -------
    time_s, energy_j : float
        Time hovered and energy drawn.
    end : int
        ``END_SOC`` (reached ``stop_it_ah``), ``END_CUTOFF``, ``END_EMPTY``, ``END_POWER`` or
        ``END_TIME`` (``t_max_s`` passed).
    """
    q_ah, r_bat = vp[L.V_QAH], vp[L.V_RBAT]
    e0, k, a, b = vp[L.V_E0], vp[L.V_KPOL], vp[L.V_AEXP], vp[L.V_BEXP]
    tau, cutoff = vp[L.V_TAU_IFILT], vp[L.V_CUTOFF_V]
    it = it0_ah
    v0 = open_circuit_voltage(it, 0.0, e0, k, q_ah, a, b)
    ifilt, _ = solve_current(power_w, v0, r_bat)
    t = 0.0
    while True:
        if it >= stop_it_ah:
            return t, power_w * t, END_SOC
        if it > q_ah - EXHAUSTED_MARGIN_AH:
            return t, power_w * t, END_EMPTY
        v0 = open_circuit_voltage(it, ifilt, e0, k, q_ah, a, b)
        current, fail = solve_current(power_w, v0, r_bat)
        if fail != 0.0:
            return t, power_w * t, END_POWER
        if v0 - r_bat * current <= cutoff:
            return t, power_w * t, END_CUTOFF
        if t >= t_max_s:
            return t, power_w * t, END_TIME
        # Trapezoid: the current at the step's end from a predicted charge.
        it_pred = it + current * dt_s / 3600.0
        v1 = open_circuit_voltage(min(it_pred, q_ah - EXHAUSTED_MARGIN_AH), ifilt, e0, k,
                                  q_ah, a, b)  # fmt: skip
        current1, _ = solve_current(power_w, v1, r_bat)
        it += 0.5 * (current + current1) * dt_s / 3600.0
        ifilt += (current - ifilt) * dt_s / tau
        t += dt_s
