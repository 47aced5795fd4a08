"""Autopilot gain tables: derived from the vehicle, or the paper's as printed.

The table has one row per PID channel (``engine.core.layout.C_*``) with the columns
``kp, ki, kd, out_lo, out_hi, derivative_filter_rad_s``; the output limits carry the flight
envelope (tilt, rates, climb and descent).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from engine.core import layout as L
from engine.vehicle import VehicleParams

__all__ = ["PAPER_GAINS", "derive_gains", "gain_table"]

#: Gains printed in the paper (kp, ki, kd), Eq. 35-50. Their units and the trim they assume are
#: not stated; with rotor speeds in rad/s they do not fly the M690A model (see
#: tests/engine/test_autopilot.py), so they are an option, not the default.
PAPER_GAINS: dict[int, tuple[float, float, float]] = {
    L.C_W: (-3556.149, -538.572, -112.917),
    L.C_Z: (2.122, 0.035, -0.387),
    L.C_P: (-6.249, -0.904, -0.219),
    L.C_PHI: (9.584, 0.798, 0.192),
    L.C_Q: (6.304, 1.174, 0.433),
    L.C_THETA: (5.191, 0.228, 0.127),
    L.C_R: (112.662, 22.778, 3.419),
    L.C_PSI: (5.288, 0.230, -0.151),
    L.C_U: (-118.004, -189.289, -17.433),
    L.C_V: (44.373, 2.774, 2.398),
    L.C_X: (0.762, 0.005, 0.014),
    L.C_Y: (0.664, 0.003, 0.001),
}

#: Derivative filter of every channel (rad/s): Simulink's PID block default N = 100.
DERIVATIVE_FILTER_RAD_S = 100.0


def derive_gains(vehicle: VehicleParams) -> dict[int, tuple[float, float, float]]:
    """PID gains (kp, ki, kd) per channel from the vehicle's linearised hover dynamics.

    Each inner plant is an integrator behind the motor lag, ``b / (s (T_e s + 1))``, with the
    control effectiveness ``b`` at hover (Ω_h the hover rotor speed, c_T and c_M the rotor
    constants, a = l/√2 the rotor offset)::

        vertical  b_w = 8 c_T Ω_h / m          (m/s² per rad/s of u1)
        roll      b_p = 8 a c_T Ω_h / I_xx     (rad/s² per rad/s of u2; a positive u2 rolls left)
        pitch     b_q = 8 a c_T Ω_h / I_yy
        yaw       b_r = 8 c_M Ω_h / I_zz

    A PI controller ``kp (1 + ω_i / s)`` puts the crossover at ω_c with
    ``kp = ω_c sqrt(1 + (ω_c T_e)²) / b`` and ``ω_i = ω_c / 5``, which leaves about 50° of
    phase margin when ω_c = 0.5 / T_e. The outer loops are each 2.5 times slower than the loop
    they drive (attitude → rate, velocity → attitude, position → velocity, z → vertical speed),
    so the cascade stays well damped for any vehicle that passes validation; the horizontal
    velocity loop sees ``U' = -g Θ``, so its gain is divided by g. Signs follow the mixer: roll
    and vertical-speed gains are negative, as the paper's are.
    """
    omega_h = vehicle.hover_rotor_speed_rad_s()
    ct, cm = vehicle.thrust_constant_n_s2(), vehicle.torque_constant_n_m_s2()
    arm = vehicle.arm_length_m / math.sqrt(2.0)
    te = vehicle.motor_time_constant_s
    g = vehicle.gravity_m_s2
    w_rate = vehicle.autopilot.rate_bandwidth_rad_s or 0.5 / te
    w_att = w_rate / 2.5
    w_vel = w_att / 2.5
    w_pos = w_vel / 2.5
    w_wz = w_rate / 2.5
    w_z = w_wz / 2.5

    def pi(b: float, wc: float) -> tuple[float, float, float]:
        kp = wc * math.sqrt(1.0 + (wc * te) ** 2) / b
        return kp, kp * wc / 5.0, 0.0

    b_w = 8.0 * ct * omega_h / vehicle.mass_kg
    b_p = 8.0 * arm * ct * omega_h / vehicle.ixx_kg_m2
    b_q = 8.0 * arm * ct * omega_h / vehicle.iyy_kg_m2
    b_r = 8.0 * cm * omega_h / vehicle.izz_kg_m2
    roll, pitch, yaw, vert = pi(b_p, w_rate), pi(b_q, w_rate), pi(b_r, w_rate), pi(b_w, w_wz)
    kv = w_vel / g
    return {
        L.C_P: (-roll[0], -roll[1], 0.0),
        L.C_Q: pitch,
        L.C_R: yaw,
        L.C_W: (-vert[0], -vert[1], 0.0),
        L.C_PHI: (w_att, 0.0, 0.0),
        L.C_THETA: (w_att, 0.0, 0.0),
        L.C_PSI: (w_att, 0.0, 0.0),
        L.C_U: (-kv, -kv * w_vel / 4.0, 0.0),
        L.C_V: (kv, kv * w_vel / 4.0, 0.0),
        L.C_X: (w_pos, 0.0, 0.0),
        L.C_Y: (w_pos, 0.0, 0.0),
        L.C_Z: (w_z, 0.0, 0.0),
    }


def gain_table(vehicle: VehicleParams) -> NDArray[np.float64]:
    """The kernel's gain table for ``vehicle`` (its ``autopilot.gains`` picks the source)."""
    ap = vehicle.autopilot
    gains = PAPER_GAINS if ap.gains == "paper" else derive_gains(vehicle)
    omega_h = vehicle.hover_rotor_speed_rad_s()
    big = 1e9  # inner loops: the mixer's clamp to the motor range is their limit
    limits = {
        L.C_X: (-big, big),
        L.C_Y: (-big, big),
        L.C_U: (-ap.max_tilt_rad, ap.max_tilt_rad),
        L.C_V: (-ap.max_tilt_rad, ap.max_tilt_rad),
        L.C_PHI: (-ap.max_rate_rad_s, ap.max_rate_rad_s),
        L.C_THETA: (-ap.max_rate_rad_s, ap.max_rate_rad_s),
        L.C_PSI: (-ap.max_yaw_rate_rad_s, ap.max_yaw_rate_rad_s),
        L.C_Z: (-ap.max_climb_m_s, ap.max_descent_m_s),
        L.C_P: (-0.5 * omega_h, 0.5 * omega_h),
        L.C_Q: (-0.5 * omega_h, 0.5 * omega_h),
        L.C_R: (-0.3 * omega_h, 0.3 * omega_h),
        L.C_W: (-0.8 * omega_h, 0.8 * omega_h),
    }
    table = np.zeros((L.NCHAN, L.NG))
    for ch in range(L.NCHAN):
        table[ch, L.G_KP : L.G_KD + 1] = gains[ch]
        table[ch, L.G_LO], table[ch, L.G_HI] = limits[ch]
        table[ch, L.G_N] = DERIVATIVE_FILTER_RAD_S
    return table
