"""Tests of app.missions.geodesy (WGS-84 <-> local NED via pymap3d)."""

from __future__ import annotations

import numpy as np
import pymap3d
import pytest

from app.missions.geodesy import (
    GeoPoint,
    flight_ned_to_geodetic,
    geodetic_to_flight_ned,
    geodetic_to_ned,
    ned_to_geodetic,
)


def test_equator_degree_lengths():
    # Published WGS-84 values: 1° of latitude at the equator is 110.574 km (meridian radius
    # a(1 - e²) = 6 335 439 m), 1° of longitude is 111.320 km (a = 6 378 137 m).
    home = GeoPoint(0.0, 0.0, 0.0)
    north = geodetic_to_ned(0.001, 0.0, 0.0, home=home)[0]
    east = geodetic_to_ned(0.0, 0.001, 0.0, home=home)[0]
    assert north[0] == pytest.approx(110.574, abs=1e-3)
    assert east[1] == pytest.approx(111.3195, abs=1e-3)
    # The point on the ellipsoid 111 m away lies d²/(2R) ≈ 1 mm below the tangent plane.
    assert east[2] == pytest.approx(111.3195**2 / (2 * 6378137.0), abs=1e-5)


def test_matches_pymap3d_documented_case():
    # pymap3d's own test case (tests/test_ned.py): observer (42, -82, 200), target at
    # azimuth 33°, elevation 70°, slant range 1000 m.
    lla0 = (42.0, -82.0, 200.0)
    lat, lon, alt = pymap3d.aer2geodetic(33.0, 70.0, 1000.0, *lla0)
    ned = geodetic_to_ned(lat, lon, alt, home=GeoPoint(*lla0))[0]
    horiz = 1000.0 * np.cos(np.radians(70.0))
    expect = [horiz * np.cos(np.radians(33.0)), horiz * np.sin(np.radians(33.0)), -939.6926]
    assert ned == pytest.approx(expect, abs=1e-3)


@pytest.mark.parametrize("home", [GeoPoint(47.4, 8.5, 480.0), GeoPoint(-35.36, 149.16, 584.0)])
def test_round_trip_centimetres_over_10_km(home):
    rng = np.random.default_rng(0)
    ned = np.column_stack([rng.uniform(-10e3, 10e3, (50, 2)), rng.uniform(-300, 0, 50)])
    lat, lon, alt = ned_to_geodetic(ned, home=home)
    assert np.max(np.abs(geodetic_to_ned(lat, lon, alt, home=home) - ned)) < 0.01
    lat, lon, alt = flight_ned_to_geodetic(ned, home=home)
    assert alt == pytest.approx(home.alt_m - ned[:, 2])
    assert np.max(np.abs(geodetic_to_flight_ned(lat, lon, alt, home=home) - ned)) < 0.01


def test_flight_frame_keeps_altitude_where_tangent_plane_drops():
    home = GeoPoint(47.4, 8.5, 480.0)
    lat, lon, _ = ned_to_geodetic([[10_000.0, 0.0, 0.0]], home=home)
    exact = geodetic_to_ned(lat, lon, 480.0, home=home)[0]
    flight = geodetic_to_flight_ned(lat, lon, 480.0, home=home)[0]
    assert exact[2] == pytest.approx(7.85, abs=0.05)  # curvature drop at 10 km
    assert flight[2] == 0.0
    assert flight[:2] == pytest.approx(exact[:2], abs=0.02)


@pytest.mark.parametrize(
    ("args", "field"), [((200.0, 0.0), "lat_deg"), ((0.0, 181.0), "lon_deg"), ((np.nan, 0), "lat")]
)
def test_geopoint_refuses_bad_values(args, field):
    with pytest.raises(ValueError, match=field):
        GeoPoint(*args)
