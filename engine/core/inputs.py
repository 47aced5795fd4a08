"""The flight kernel's inputs, bundled: what each run flies, how the flight is stepped, where
the results go (:func:`engine.core.loop.fly`, :func:`engine.core.loop.fly_block`).

Three named tuples instead of 22 positional parameters. Numba passes a named tuple of arrays
and numbers as one typed value and unpacks it at compile time, so the bundle costs nothing at
run time (``tests/benchmarks/bench_kernel_phases.py`` A/B, docs/performance.md). The fields'
Python types are part of the compiled signature: build the tuples with :func:`run_arrays`,
:func:`flight_config` and :func:`outputs`, which convert numbers to ``float`` / ``int``, so that
one compiled kernel serves every caller.

Shapes: R runs (rows of every per-run array), m route points, n turbulence samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray


class RunArrays(NamedTuple):
    """Per-run inputs; row ``r`` is run ``r``."""

    #: (R, NX) initial states (layout in :mod:`engine.core.layout`).
    state0: NDArray[np.float64]
    #: (R, NV) vehicle parameters (``VehicleParams.to_array``).
    vp: NDArray[np.float64]
    #: (R, NCHAN, NG) autopilot gain tables.
    gains: NDArray[np.float64]
    #: (R, 3) mean wind in NED (m/s), Eq. 24.
    wind_mean: NDArray[np.float64]
    #: (R, n, 3) turbulence in NED (m/s) sampled every ``FlightConfig.turb_dt`` s from t = 0
    #: (n may be 0); every run on the same time grid.
    turb: NDArray[np.float64]
    #: (R,) initial commanded yaw (rad).
    yaw0: NDArray[np.float64]
    #: (R, 4) slew limits of the commanded velocity and rates (``autopilot.control``).
    accel: NDArray[np.float64]
    #: (R, 3 or 6) final landing: below ``landing[0]`` metres on the landing leg, descend at no
    #: more than ``landing[1]`` m/s (ArduCopter's LAND_ALT_LOW and LAND_SPEED); ``landing[2]``: the
    #: run's factor on the route's leg speeds (1.0; a cruise-speed sweep flies one route built
    #: at 1 m/s with each run's speed here). Optional ``landing[3:6]`` (R, 6): a timed route's
    #: track scaler gain (0: on the clock), its time constant (s), and 1.0 to feed an S-curve
    #: reference's acceleration forward (``engine.core.guidance.guide_timed``).
    landing: NDArray[np.float64]
    #: (R,) int64: steps before a flight counts as over its time limit.
    max_steps: NDArray[np.int64]


class FlightConfig(NamedTuple):
    """What every run of a call shares: the route and the stepping."""

    #: (m, NR) route points (``engine.mission.build_route``); row 0 is the start.
    route: NDArray[np.float64]
    #: Carrot distance (m).
    lookahead_m: float
    #: Waypoint acceptance radius (m).
    radius_m: float
    #: Step of the turbulence time grid (s).
    turb_dt: float
    #: Integration step (s).
    dt_s: float
    #: Controller period, in steps.
    ctrl_every: int
    #: Output period, in steps.
    out_every: int


class Outputs(NamedTuple):
    """Where the kernel writes."""

    #: (R, >= max_steps // out_every + 2, NOUT) output samples.
    out: NDArray[np.float64]
    #: (R, NY) status, reason, end time, number of samples, energy ... (``layout.Y_*``).
    summary: NDArray[np.float64]
    #: (>= slot0 + R,) shared with the caller, who may read it while the kernel runs (another
    #: thread, or shared memory of another process): every ``K_EVERY`` steps run ``r`` writes
    #: its simulated time into ``shared[slot0 + r]``, and stops with ``ST_CANCELLED`` when
    #: ``shared[K_CANCEL]`` is non-zero.
    shared: NDArray[np.float64]
    #: Slot of run 0 in ``shared`` (>= 1).
    slot0: int


def run_arrays(state0: NDArray[np.float64], vp: NDArray[np.float64], gains: NDArray[np.float64],
               wind_mean: NDArray[np.float64], turb: NDArray[np.float64],
               yaw0: NDArray[np.float64], accel: NDArray[np.float64],
               landing: NDArray[np.float64],
               max_steps: NDArray[np.int64]) -> RunArrays:  # fmt: skip
    """A :class:`RunArrays` of C-contiguous float64 arrays (``max_steps`` int64)."""
    f = np.ascontiguousarray
    return RunArrays(f(state0, np.float64), f(vp, np.float64), f(gains, np.float64),
                     f(wind_mean, np.float64), f(turb, np.float64), f(yaw0, np.float64),
                     f(accel, np.float64), f(landing, np.float64),
                     f(max_steps, np.int64))  # fmt: skip


def flight_config(route: NDArray[np.float64], lookahead_m: float, radius_m: float,
                  turb_dt: float, dt_s: float, ctrl_every: int,
                  out_every: int) -> FlightConfig:  # fmt: skip
    """A :class:`FlightConfig` with its numbers as ``float`` and ``int``."""
    return FlightConfig(np.ascontiguousarray(route, np.float64), float(lookahead_m),
                        float(radius_m), float(turb_dt), float(dt_s), int(ctrl_every),
                        int(out_every))  # fmt: skip


def outputs(out: NDArray[np.float64], summary: NDArray[np.float64],
            shared: NDArray[np.float64], slot0: int) -> Outputs:  # fmt: skip
    """An :class:`Outputs`; the arrays are written in place (no copies made)."""
    return Outputs(out, summary, shared, int(slot0))
