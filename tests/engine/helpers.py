"""Small wrappers to evaluate the kernels at one state."""

from __future__ import annotations

import numpy as np

from engine.core import layout as L
from engine.core.dynamics import derivatives
from engine.vehicle import VehicleParams


def rates(
    vehicle: VehicleParams,
    state: np.ndarray,
    omega_cmd: np.ndarray | None = None,
    wind_ned: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> tuple[np.ndarray, np.ndarray]:
    """State derivative and auxiliary outputs at ``state``."""
    ds, aux = np.zeros(L.NX), np.zeros(L.NA)
    cmd = state[L.S_OMEGA : L.S_OMEGA + 4].copy() if omega_cmd is None else omega_cmd
    derivatives(state, vehicle.to_array(), cmd, np.array(wind_ned, dtype=float), ds, aux)
    return ds, aux


def hover_state(vehicle: VehicleParams) -> np.ndarray:
    s = np.zeros(L.NX)
    s[L.S_Z] = -10.0
    s[L.S_OMEGA : L.S_OMEGA + 4] = vehicle.hover_rotor_speed_rad_s()
    return s
