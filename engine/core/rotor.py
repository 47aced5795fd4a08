"""Rotor aerodynamics and motor efficiency (Jacewicz et al. 2022, Eq. 18-22 and 57).

All functions are scalar numba kernels.
"""

from __future__ import annotations

from engine._jit import njit
from engine.core.fastmath import fma


@njit
def forward_flight_corrections(airspeed_m_s: float, vmax_m_s: float) -> tuple[float, float, float]:
    """Per-rotor thrust, torque and drag corrections from the FLIGHTLAB fits (Eq. 20-22).

    Parameters
    ----------
    airspeed_m_s : float
        Total airspeed V_tot (m/s), Eq. 12.
    vmax_m_s : float
        Upper end of the fitted range (m/s); the airspeed is clamped to ``[0, vmax_m_s]``.

    Returns
    -------
    dthrust_n : float
        ΔT (N), added to the rotor's z force ``-T + ΔT`` (negative: more lift at speed).
    dtorque_n_m : float
        ΔM (N m), reducing the rotor's aerodynamic torque.
    drag_n : float
        ΔX (N), rotor drag opposing the horizontal airspeed.

    References
    ----------
    Jacewicz et al., Energies 2022, 15, 7136, Eq. 20-22 (fits valid for about 0-14 m/s).
    """
    v = min(max(airspeed_m_s, 0.0), vmax_m_s)
    # Horner's scheme, one rounding per degree (fma, engine.core.fastmath).
    dthrust = fma(fma(2.698e-3, v, -3.636e-2), v, -2.499e-2) * v
    dtorque = fma(fma(fma(fma(3.702e-7, v, -1.043e-5), v, 6.307e-5), v, 8.792e-5), v, 3.363e-4) * v
    drag = fma(fma(1.207e-4, v, -2.507e-3), v, 4.553e-2) * v
    return dthrust, dtorque, drag


@njit
def motor_efficiency(omega_rad_s: float, a0: float, a1: float, a2: float, a3: float, a4: float,
                     a5: float, floor: float) -> float:  # fmt: skip
    """Motor + ESC efficiency f_r as a fifth-order polynomial of the rotor speed in rpm (Eq. 57).

    The speed is clamped to the fitted 0-6000 rpm and the result to ``[floor, 1]``, so that a
    spinning-down rotor can make the power neither negative nor infinite.
    """
    rpm = min(max(omega_rad_s * 9.549296585513721, 0.0), 6000.0)  # 60 / (2 pi)
    eff = fma(fma(fma(fma(fma(a5, rpm, a4), rpm, a3), rpm, a2), rpm, a1), rpm, a0)
    return min(max(eff, floor), 1.0)
