"""Tests of the survey pattern generators (engine.survey)."""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import InvalidParameterError
from engine.mission import MissionSpec, build_route
from engine.survey import (
    PAPER_LONG_SURVEY_REGION_NE_M,
    Camera,
    boustrophedon,
    camera_track_spacing_m,
    creeping_line,
    expanding_square,
    fly_patterns,
    major_axis_bearing_deg,
    paper_long_survey_waypoints,
    parallel_track,
    sector_search,
)

RECT = np.array([[0.0, 0.0], [0.0, 200.0], [120.0, 200.0], [120.0, 0.0]])


def _rotated_rect(deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return RECT @ np.array([[c, s], [-s, c]]) + np.array([500.0, -300.0])


PENTAGON = np.array([[0.0, 0.0], [-20.0, 90.0], [60.0, 150.0], [130.0, 80.0], [110.0, -10.0]])


def _path_distance(points: np.ndarray, path_ne: np.ndarray) -> np.ndarray:
    """Distance from each point to the polyline ``path_ne``."""
    a, b = path_ne[:-1], path_ne[1:]
    ab = b - a
    t = np.einsum("pkj,kj->pk", points[:, None, :] - a[None], ab) / np.maximum(
        np.einsum("kj,kj->k", ab, ab), 1e-12
    )
    closest = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.min(np.linalg.norm(points[:, None, :] - closest, axis=2), axis=1)


def _grid_in(poly: np.ndarray, step: float = 1.0) -> np.ndarray:
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    n, e = np.meshgrid(np.arange(lo[0], hi[0] + step, step), np.arange(lo[1], hi[1] + step, step))
    pts = np.column_stack([n.ravel(), e.ravel()])
    return pts[_inside(poly, pts, tol=0.0)]


def _inside(poly: np.ndarray, pts: np.ndarray, tol: float) -> np.ndarray:
    edges = np.roll(poly, -1, axis=0) - poly
    rel = pts[:, None, :] - poly[None]
    cross = (edges[None, :, 0] * rel[..., 1] - edges[None, :, 1] * rel[..., 0]) / np.hypot(
        edges[:, 0], edges[:, 1]
    )
    # Either winding: all signs agree.
    return np.all(cross >= -tol, axis=1) | np.all(cross <= tol, axis=1)


def _sample_path(path_ne: np.ndarray, n: int = 50) -> np.ndarray:
    t = np.linspace(0.0, 1.0, n)[:, None, None]
    return (path_ne[:-1][None] + t * (path_ne[1:] - path_ne[:-1])[None]).reshape(-1, 2)


@pytest.mark.parametrize("poly", [RECT, _rotated_rect(30.0), PENTAGON], ids=["rect", "rot", "pent"])
@pytest.mark.parametrize("generator", [creeping_line, parallel_track])
def test_legs_stay_inside_region(poly, generator):
    wps = generator(poly, alt_m=40.0, spacing_m=17.0)
    assert np.all(wps[:, 2] == -40.0)
    assert np.all(_inside(poly, _sample_path(wps[:, :2]), tol=1e-6))


@pytest.mark.parametrize("poly", [RECT, _rotated_rect(30.0)], ids=["rect", "rot"])
@pytest.mark.parametrize("generator", [creeping_line, parallel_track])
@pytest.mark.parametrize("spacing", [17.0, 25.0, 60.0])
def test_coverage_complete_in_rectangles(poly, generator, spacing):
    wps = generator(poly, alt_m=40.0, spacing_m=spacing)
    dist = _path_distance(_grid_in(poly), wps[:, :2])
    assert dist.max() <= spacing / 2 + 1e-6


def test_coverage_in_pentagon_bounded_by_corner_angle():
    spacing = 15.0
    wps = parallel_track(PENTAGON, alt_m=40.0, spacing_m=spacing)
    dist = _path_distance(_grid_in(PENTAGON), wps[:, :2])
    # Strips between lines are covered; only extreme corners may be up to (s/2)/sin(angle).
    assert np.mean(dist <= spacing / 2 + 1e-6) > 0.99
    assert dist.max() <= (spacing / 2) / np.sin(np.radians(45.0))


def test_leg_counts_and_directions():
    # RECT: 120 m N-S by 200 m E-W, so the major axis runs east-west.
    assert major_axis_bearing_deg(RECT) == pytest.approx(90.0)
    creeping = creeping_line(RECT, alt_m=30.0, spacing_m=20.0)
    # E-W extent 200 m, lines from 10 to 190 m at <= 20 m: 9 gaps -> 10 legs, all north-south.
    assert creeping.shape == (20, 3)
    assert np.allclose(creeping[0::2, 1], creeping[1::2, 1])
    assert creeping[0, 1] == pytest.approx(10.0) and creeping[-1, 1] == pytest.approx(190.0)
    parallel = parallel_track(RECT, alt_m=30.0, spacing_m=20.0)
    # N-S extent 120 m, lines 10..110 m: 5 gaps -> 6 legs, east-west, full width.
    assert parallel.shape == (12, 3)
    assert np.allclose(parallel[0::2, 0], parallel[1::2, 0])
    assert np.allclose(np.abs(parallel[0::2, 1] - parallel[1::2, 1]), 200.0)


def test_first_leg_starts_at_first_vertex_corner():
    wps = parallel_track(np.roll(RECT, -2, axis=0), alt_m=30.0, spacing_m=20.0)
    assert wps[0, :2] == pytest.approx([110.0, 200.0])


def test_camera_sets_spacing():
    cam = Camera(sensor_width_mm=13.2, focal_length_mm=8.8, side_overlap=0.7)
    # Footprint 30 m * 13.2 / 8.8 = 45 m; 30 % of it is 13.5 m.
    assert camera_track_spacing_m(cam, alt_m=30.0) == pytest.approx(13.5)
    by_cam = boustrophedon(RECT, alt_m=30.0, bearing_deg=0.0, camera=cam)
    by_spacing = boustrophedon(RECT, alt_m=30.0, bearing_deg=0.0, spacing_m=13.5)
    assert np.array_equal(by_cam, by_spacing)


def test_paper_long_mission_reconstruction():
    wps = paper_long_survey_waypoints()
    assert wps.shape == (43, 3)
    assert np.all(wps[:, 2] == -30.0)
    assert wps[0] == pytest.approx([0.0, 0.0, -30.0])
    assert wps[-1] == pytest.approx([0.0, 0.0, -30.0], abs=1e-6)
    seg = np.diff(wps[:, :2], axis=0)
    north_south = np.abs(seg[:, 1]) < 1e-6
    east_west = np.abs(seg[:, 0]) < 1e-6
    legs_ns = north_south & (np.abs(seg[:, 0]) > 170.0)
    legs_ew = east_west & (np.abs(seg[:, 1]) > 250.0)
    assert legs_ns.sum() == 9 and legs_ew.sum() == 13
    turns = ~(legs_ns | legs_ew)
    assert turns.sum() == 20
    # Creeping-line legs ~32 m apart, parallel-track legs ~14.6 m apart.
    assert np.diff(np.unique(wps[:18, 1].round(6))) == pytest.approx(np.full(8, 255 / 8))
    assert np.diff(np.unique(wps[17:, 0].round(6))) == pytest.approx(np.full(12, 175 / 12))
    assert np.all(_inside(PAPER_LONG_SURVEY_REGION_NE_M, _sample_path(wps[:, :2]), tol=1e-6))
    route = build_route(MissionSpec(waypoints_ned_m=wps))
    # Ground start, top of climb (= first waypoint), 42 more waypoints, landing.
    assert route.shape[0] == 45


def test_expanding_square_legs_grow_by_spacing():
    wps = expanding_square([0.0, 0.0], alt_m=30.0, spacing_m=10.0, n_legs=6)
    legs = np.linalg.norm(np.diff(wps[:, :2], axis=0), axis=1)
    assert legs == pytest.approx([10, 10, 20, 20, 30, 30])
    assert wps[1, :2] == pytest.approx([10.0, 0.0])
    assert wps[2, :2] == pytest.approx([10.0, 10.0])  # right turn: from north to east


def test_expanding_square_stops_at_region_edge():
    square = np.array([[-50.0, -50.0], [-50.0, 50.0], [50.0, 50.0], [50.0, -50.0]])
    wps = expanding_square([0.0, 0.0], alt_m=30.0, spacing_m=10.0, region_ne_m=square)
    assert np.all(np.abs(wps[:, :2]) <= 50.0 + 1e-9)
    # 20 legs end at the corner (-50, -50); the 21st (110 m) would leave the square.
    assert len(wps) == 21
    assert wps[-1, :2] == pytest.approx([-50.0, -50.0])


def test_sector_search_three_sectors():
    wps = sector_search([10.0, 20.0], alt_m=30.0, radius_m=100.0)
    assert wps.shape == (10, 3)
    legs = np.linalg.norm(np.diff(wps[:, :2], axis=0), axis=1)
    assert legs == pytest.approx(np.full(9, 100.0))  # equilateral triangles
    bearings = np.degrees(np.arctan2(wps[1:, 1] - 20.0, wps[1:, 0] - 10.0)) % 360
    outer = np.sort(bearings[np.linalg.norm(wps[1:, :2] - [10, 20], axis=1) > 1])
    assert outer == pytest.approx([0, 60, 120, 180, 240, 300])


def test_fly_patterns_merges_and_returns():
    a = np.array([[0.0, 0.0, -30.0], [10.0, 0.0, -30.0]])
    b = np.array([[10.0, 0.0, -30.0], [10.0, 10.0, -30.0]])
    path = fly_patterns([a, b], return_to_start=True)
    assert path.tolist() == [[0, 0, -30], [10, 0, -30], [10, 10, -30], [0, 0, -30]]


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"region_ne_m": [[0, 0], [0, 1], [1, 1]]}, "region_ne_m"),
        ({"region_ne_m": [[0, 0], [10, 10], [0, 10], [10, 0]]}, "region_ne_m"),
        ({"spacing_m": -1.0}, "spacing_m"),
        ({"spacing_m": None}, "spacing_m"),
        ({"alt_m": 0.0}, "alt_m"),
    ],
)
def test_bad_input_names_field(kwargs, field):
    args = {"region_ne_m": RECT, "alt_m": 30.0, "spacing_m": 10.0} | kwargs
    with pytest.raises(InvalidParameterError) as err:
        creeping_line(**args)
    assert err.value.field == field


def test_sector_search_refuses_even_sectors_and_leaving_region():
    with pytest.raises(InvalidParameterError, match="n_sectors"):
        sector_search([0.0, 0.0], alt_m=30.0, radius_m=10.0, n_sectors=4)
    with pytest.raises(InvalidParameterError, match="radius_m"):
        sector_search([10.0, 10.0], alt_m=30.0, radius_m=500.0, region_ne_m=RECT)
