"""Where a flown track passes the mission's waypoints (for ``engine.navigation.waypoint_passes``).

One pass over the output samples for all the waypoints, in a loop: each waypoint's search
starts where the previous one was passed, so the waypoints cannot be searched at once, and
doing it in numpy cost a few array calls per waypoint (5 ms for the long survey's 43).
"""

from __future__ import annotations

import math

import numpy as np

from engine._jit import njit


@njit
def _distance(series: np.ndarray, i: int, wx: float, wy: float, wz: float) -> float:
    """Distance (m) from sample ``i``'s position (columns 1-3) to ``(wx, wy, wz)``: the sum of
    squares in the order ``numpy.linalg.norm(rows, axis=1)`` adds them (x² + y², then + z²)."""
    dx, dy, dz = series[i, 1] - wx, series[i, 2] - wy, series[i, 3] - wz
    return math.sqrt((dx * dx + dy * dy) + dz * dz)


@njit
def pass_indices(series: np.ndarray, waypoints: np.ndarray, gate: float,
                 out: np.ndarray) -> None:  # fmt: skip
    """The sample at which each waypoint is passed, into ``out`` (m,) int64; -1 where none.

    Parameters
    ----------
    series : ndarray(float, ndim=2), shape (n, >= 4)
        Output samples with the NED position (m) in columns 1-3.
    waypoints : ndarray(float, ndim=2), shape (m, 3)
        NED positions (m), in mission order.
    gate : float
        Distance (m) within which the track counts as near a waypoint.

    A waypoint is passed at the sample closest to it (the first of equals; the first NaN
    distance if there is one, as ``numpy.argmin``) within the first stretch of samples within
    ``gate`` of it, from the previous waypoint's pass on (its own sample included); not passed
    if the track never comes within ``gate`` from there: the next waypoint searches from the
    same sample.
    """
    n = series.shape[0]
    start = 0
    for j in range(waypoints.shape[0]):
        wx, wy, wz = waypoints[j, 0], waypoints[j, 1], waypoints[j, 2]
        first = -1
        for i in range(start, n):
            if _distance(series, i, wx, wy, wz) <= gate:
                first = i
                break
        if first < 0:
            out[j] = -1
            continue
        k, best, nan = first, _distance(series, first, wx, wy, wz), False
        for i in range(first + 1, n):
            d = _distance(series, i, wx, wy, wz)
            if d > gate:
                break
            if nan:
                continue
            if d != d:  # NaN: numpy.argmin's answer
                k, nan = i, True
            elif d < best:
                k, best = i, d
        out[j] = k
        start = k
