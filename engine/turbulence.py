"""Seeded Dryden turbulence on a time grid, in NED (Eq. 25-31), for the flight kernel to
interpolate."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from engine.core import layout as L
from engine.core.wind import body_to_ned, dryden_filters, dryden_scales, dryden_series
from engine.mission import MissionSpec
from engine.wind import PAPER_TURBULENCE_SEEDS, WindSpec

__all__ = ["PAPER_TURBULENCE_SEEDS", "turbulence_ned"]


def turbulence_ned(wind: WindSpec, mission: MissionSpec, route: NDArray[np.float64],
                   duration_s: float,
                   noise_cache: dict[tuple[int, ...], NDArray[np.float64]] | None = None,
                   ) -> NDArray[np.float64]:  # fmt: skip
    """Seeded Dryden turbulence in NED on the grid ``k * wind.turbulence_dt_s`` (m/s).

    The longitudinal component lies along the mean wind (north when there is none), the lateral
    one 90° to its right, the vertical one down. Returns an empty array without turbulence.
    """
    if not wind.turbulence or wind.speed_m_s <= 0.0:
        return np.zeros((0, 3))
    altitude = wind.turbulence_altitude_m
    if altitude is None:
        altitude = float(-route[:, L.R_Z].min())
    airspeed = wind.turbulence_airspeed_m_s
    if airspeed is None:
        airspeed = max(wind.speed_m_s + mission.cruise_speed_m_s, 1.0)
    lengths, sigmas = dryden_scales(altitude, wind.speed_m_s)
    ad, ld, c, l0 = dryden_filters(lengths, sigmas, airspeed, wind.turbulence_dt_s)
    n = math.ceil(duration_s / wind.turbulence_dt_s) + 2
    noise = _noise(wind.seeds, n, noise_cache)
    body = np.empty((n, 3))
    dryden_series(ad, ld, c, l0, noise, body)
    chi = wind.from_azimuth_rad + math.pi  # the direction the wind blows towards
    ned = np.empty_like(body)
    body_to_ned(body, math.cos(chi), math.sin(chi), ned)
    return ned


def _noise(seeds: tuple[int, int, int], n: int,
           cache: dict[tuple[int, ...], NDArray[np.float64]] | None) -> NDArray[np.float64]:
    """White noise of the three turbulence streams, shape (3, >= n + 1, 2).

    ``cache`` (one batch's) keeps the longest draw per seed triple: the runs of a Monte-Carlo
    batch share their seeds, and drawing is most of the cost of the turbulence. A longer draw
    starts with the same numbers as a shorter one (one stream per seed, filled in order).
    """
    key = tuple(int(x) for x in seeds)
    noise = None if cache is None else cache.get(key)
    if noise is None or noise.shape[1] < n + 1:
        noise = np.stack([np.random.RandomState(seed).standard_normal((n + 1, 2))
                          for seed in seeds])  # fmt: skip
        if cache is not None:
            cache[key] = noise
    return noise
