"""Small wrappers to evaluate the kernels at one state, or compile them in a fresh process."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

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
    omega = state[L.S_OMEGA : L.S_OMEGA + 4] if omega_cmd is None else omega_cmd
    cmd = np.concatenate([omega, np.asarray(wind_ned, dtype=float)])
    out = np.zeros(L.NX + L.NA)
    s = np.ascontiguousarray(state, dtype=float)
    derivatives(s, vehicle.to_array(), cmd, out, np.zeros(6), 1)
    return out[: L.NX], out[L.NX :]


def hover_state(vehicle: VehicleParams) -> np.ndarray:
    s = np.zeros(L.NX)
    s[L.S_Z] = -10.0
    s[L.S_OMEGA : L.S_OMEGA + 4] = vehicle.hover_rotor_speed_rad_s()
    return s


def fresh_compile(script: str, arg: str, cache_dir: Path) -> dict[str, Any]:
    """The JSON object that ``script`` prints last, run with ``arg`` in a fresh interpreter and
    numba cache folder (machine code loaded from a cache has no assembly to inspect)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    done = subprocess.run([sys.executable, "-c", script, arg], env=env, capture_output=True,
                          text=True, timeout=300, check=True)  # fmt: skip
    out: dict[str, Any] = json.loads(done.stdout.strip().splitlines()[-1])
    return out


def fresh_compile_on_off(script: str, folder: Path) -> dict[bool, dict[str, Any]]:
    """:func:`fresh_compile` of ``script`` with its switch on (``"1"``) and off (``"0"``), each
    in a cache folder of its own under ``folder``: the result per setting."""
    return {on: fresh_compile(script, "1" if on else "0", folder / str(on)) for on in (True, False)}
