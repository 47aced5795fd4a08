"""WGS-84 geodetic coordinates and the local NED frame at a home point (via pymap3d).

Two conversions are offered:

* :func:`geodetic_to_ned` / :func:`ned_to_geodetic`: the exact local tangent-plane NED frame
  (pymap3d ``geodetic2ned`` / ``ned2geodetic``), in which a point 10 km away at the home's
  altitude is about 7.8 m *below* the plane (Earth curvature).
* :func:`geodetic_to_flight_ned` / :func:`flight_ned_to_geodetic`: the frame the engine flies in,
  as an autopilot does: north and east on the tangent plane, and ``down = -(alt - home alt)``,
  so a mission flown at constant altitude stays at constant ``z``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pymap3d
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "GeoPoint",
    "flight_ned_to_geodetic",
    "geodetic_to_flight_ned",
    "geodetic_to_ned",
    "ned_to_geodetic",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class GeoPoint:
    """A WGS-84 position: latitude and longitude (degrees), altitude above mean sea level (m).

    The altitude is used as the ellipsoidal height (the geoid separation, tens of metres, is
    the same for home and for every waypoint of a mission and cancels out).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_m"):
            if not np.isfinite(getattr(self, name)):
                raise ValueError(f"{name}: is not a finite number")
        if abs(self.lat_deg) > 90.0:
            raise ValueError(f"lat_deg: {self.lat_deg} is outside [-90, 90]")
        if abs(self.lon_deg) > 180.0:
            raise ValueError(f"lon_deg: {self.lon_deg} is outside [-180, 180]")


def geodetic_to_ned(
    lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, *, home: GeoPoint
) -> Array:
    """Exact local NED coordinates (m) of geodetic points, shape (n, 3)."""
    n, e, d = pymap3d.geodetic2ned(
        _arr(lat_deg), _arr(lon_deg), _arr(alt_m), home.lat_deg, home.lon_deg, home.alt_m
    )
    return np.column_stack([n, e, d]).astype(np.float64)


def ned_to_geodetic(ned_m: ArrayLike, *, home: GeoPoint) -> tuple[Array, Array, Array]:
    """Latitude, longitude (degrees) and altitude (m) of exact local NED points (n, 3)."""
    ned = np.atleast_2d(np.asarray(ned_m, dtype=np.float64))
    lat, lon, alt = pymap3d.ned2geodetic(
        ned[:, 0], ned[:, 1], ned[:, 2], home.lat_deg, home.lon_deg, home.alt_m
    )
    return _arr(lat), _arr(lon), _arr(alt)


def geodetic_to_flight_ned(
    lat_deg: ArrayLike, lon_deg: ArrayLike, alt_m: ArrayLike, *, home: GeoPoint
) -> Array:
    """Engine-frame coordinates (m), shape (n, 3): tangent-plane north, east; altitude as -z.

    Parameters
    ----------
    lat_deg, lon_deg : array_like(float)
        Geodetic position (degrees).
    alt_m : array_like(float)
        Altitude above mean sea level (m).
    home : GeoPoint
        Origin of the frame.
    """
    alt = _arr(alt_m)
    ned = geodetic_to_ned(lat_deg, lon_deg, alt, home=home)
    ned[:, 2] = -(alt - home.alt_m)
    return ned


def flight_ned_to_geodetic(ned_m: ArrayLike, *, home: GeoPoint) -> tuple[Array, Array, Array]:
    """Inverse of :func:`geodetic_to_flight_ned`: latitude, longitude (deg), altitude AMSL (m).

    One correction step moves the point along the vertical until its altitude is the wanted
    one, so that converting back returns ``ned_m`` to well under a millimetre at 10 km.
    """
    ned = np.atleast_2d(np.asarray(ned_m, dtype=np.float64)).copy()
    want_alt = home.alt_m - ned[:, 2]
    for _ in range(2):
        lat, lon, alt = ned_to_geodetic(ned, home=home)
        ned[:, 2] += alt - want_alt
    lat, lon, _ = ned_to_geodetic(ned, home=home)
    return lat, lon, want_alt


def _arr(values: ArrayLike) -> Array:
    return np.atleast_1d(np.asarray(values, dtype=np.float64))
