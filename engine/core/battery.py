"""Battery: modified Shepherd model with filtered current (Eq. 61-62), scalar kernels.

The terminal voltage is affine in the current I for a given drawn charge ``it`` and filtered
current I*::

    U = V0(it, I*) - R I,   V0 = E0 - K Q/(Q - it) (I* + it) + A exp(-B it)

and the pack must deliver the electrical power P = U I, so I solves ``R I^2 - V0 I + P = 0``
exactly (the smaller root), with no one-step lag in the algebraic loop.

References
----------
Tremblay O., Dessaint L.-A., "Experimental validation of a battery dynamic model for EV
applications", World Electric Vehicle Journal 3 (2009), and the Simscape "Battery" block; the
paper's Eq. 61 prints I where the cited model has ``it`` in the second polarisation term.
"""

from __future__ import annotations

import math

from engine._jit import njit
from engine.core.fastmath import exp_neg, fma

#: Charge margin (A h) below which the pack counts as exhausted (guards Q - it -> 0).
EXHAUSTED_MARGIN_AH = 1e-6


@njit
def open_circuit_voltage(it_ah: float, ifilt_a: float, e0_v: float, k_v_ah: float, q_ah: float,
                         a_v: float, b_per_ah: float) -> float:  # fmt: skip
    """V0 of the module docstring (V): the terminal voltage extrapolated to zero current."""
    kq = k_v_ah * q_ah / (q_ah - it_ah)
    return fma(a_v, exp_neg(-b_per_ah * it_ah), fma(-kq, ifilt_a + it_ah, e0_v))


@njit
def solve_current(power_w: float, v0_v: float, r_ohm: float) -> tuple[float, float]:
    """Battery current (A) that delivers ``power_w`` at terminal voltage ``v0_v - r_ohm*I``.

    Returns
    -------
    current_a : float
        The physical (smaller) root, or the current of maximum power when ``power_w`` exceeds
        the pack's maximum deliverable power ``v0^2 / (4 R)``.
    fail : float
        0 when the power can be delivered, 2 when it cannot.

    Branch-free (selects), so that it vectorises inside :func:`engine.core.dynamics.derivatives`.
    """
    disc = fma(v0_v, v0_v, -4.0 * r_ohm * power_w)
    # 2P / (V0 + sqrt(disc)) is the small root without cancellation for small R P.
    small_root = 2.0 * power_w / (v0_v + math.sqrt(max(disc, 0.0)))
    if disc < 0.0:
        return 0.5 * v0_v / r_ohm, 2.0
    return small_root, 0.0
