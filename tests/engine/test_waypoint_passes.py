"""``engine.navigation.waypoint_passes`` (one kernel pass, ``engine.core.passes``) gives exactly
what its numpy implementation of main 72b11ed gave (kept here as the reference), on flown
missions of every navigation model and on synthetic tracks with misses, NaNs and ties."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from engine.api import FAST_OPTIONS, SimOptions, WindSpec, simulate
from engine.mission import MissionSpec
from engine.nav_legs import sources
from engine.navigation import waypoint_passes
from engine.presets import M690A
from engine.reference import LONG_SURVEY, SHORT_TRIANGLE


def _reference(series, mission):  # type: ignore[no-untyped-def]
    """``waypoint_passes`` as of main 72b11ed (numpy, a window per waypoint)."""
    t, xyz = series[:, 0], series[:, 1:4]
    ground = np.hypot(series[:, 4], series[:, 5])
    gate = 1.5 * mission.waypoint_radius_m + 1.0
    rows = []
    start, last_t = 0, 0.0
    for j, wp in zip(sources(mission), mission.waypoints_ned_m, strict=True):
        d, near = _near(xyz, start, wp, gate)
        if near.size == 0:
            rows.append({"index": int(j), "time_s": None, "ground_speed_m_s": None,
                         "miss_m": None, "leg_time_s": None})  # fmt: skip
            continue
        first = near[0]
        gap = np.flatnonzero(d[first:] > gate)
        stop = first + (gap[0] if gap.size else d.size - first)
        k = start + first + int(np.argmin(d[first:stop]))
        rows.append({"index": int(j), "time_s": float(t[k]),
                     "ground_speed_m_s": float(ground[k]),
                     "miss_m": float(np.linalg.norm(xyz[k] - wp)),
                     "leg_time_s": float(t[k] - last_t)})  # fmt: skip
        start, last_t = k, float(t[k])
    return rows


def _near(xyz, start, wp, gate):  # type: ignore[no-untyped-def]
    width = 600
    while True:
        d = np.linalg.norm(xyz[start : start + width] - wp, axis=1)
        near = np.flatnonzero(d <= gate)
        if start + width >= xyz.shape[0] or (near.size and np.any(d[near[0]:] > gate)):
            return d, near
        width *= 2


def _same(series, mission) -> list:  # type: ignore[no-untyped-def]
    got, want = waypoint_passes(series, mission), _reference(series, mission)
    # Every float bit for bit: repr is the shortest exact one (and a NaN equals a NaN).
    assert repr(got) == repr(want)
    return got


def _vehicle(nav: str):  # type: ignore[no-untyped-def]
    return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=nav))


def test_the_long_survey_passes_are_the_reference() -> None:
    result = simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, FAST_OPTIONS)
    rows = _same(result.series, LONG_SURVEY.mission)
    assert len(rows) == 43 and all(r["time_s"] is not None for r in rows)
    assert result.waypoints == tuple(rows)


@pytest.mark.parametrize("nav", ["lookahead", "arducopter", "arducopter_legacy", "px4"])
def test_each_navigation_model_s_passes_are_the_reference(nav: str) -> None:
    mission = MissionSpec(np.array([[0, 0, -10.0], [40, 0, -10], [40, 40, -12], [0, 40, -10]]),
                          waypoint_radius_m=1.0)  # fmt: skip
    result = simulate(mission, _vehicle(nav), WindSpec(speed_m_s=5.0, turbulence=True),
                      SimOptions(dt_s=0.005, output_rate_hz=50.0))  # fmt: skip
    _same(result.series, mission)
    _same(simulate(SHORT_TRIANGLE.mission, _vehicle(nav), SHORT_TRIANGLE.wind,
                   FAST_OPTIONS).series, SHORT_TRIANGLE.mission)  # fmt: skip


def test_a_track_that_misses_waypoints_and_ends_within_a_gate() -> None:
    """A run cut short by its battery: the waypoints after the cut are never reached."""
    mission = LONG_SURVEY.mission
    result = simulate(mission, M690A, LONG_SURVEY.wind, FAST_OPTIONS)
    rows = _same(result.series[: result.series.shape[0] // 3], mission)
    assert rows[-1]["time_s"] is None and rows[0]["time_s"] is not None
    assert _same(result.series[:0], mission)[0]["time_s"] is None  # no samples at all
    # Ends inside the first waypoint's gate, before its closest sample: the stretch runs to
    # the last sample, which is the pass.
    k = int(np.flatnonzero(result.series[:, 0] == rows[0]["time_s"])[0])
    cut = _same(result.series[:k], mission)
    assert cut[0]["time_s"] == result.series[k - 1, 0] and cut[1]["time_s"] is None


def test_synthetic_tracks_with_ties_nans_and_revisits() -> None:
    rng = np.random.default_rng(2026)
    for trial in range(40):
        n = int(rng.integers(1, 3000))
        series = np.zeros((n, 6))
        series[:, 0] = np.arange(n) * 0.1
        steps = rng.choice([-1.0, 0.0, 1.0], size=(n, 3)) * rng.choice([0.5, 1.0], size=(n, 1))
        series[:, 1:4] = np.cumsum(steps, axis=0)  # a lattice walk: exact ties of distances
        series[:, 3] = -np.abs(series[:, 3]) - 1.0  # above the ground
        series[:, 4:6] = rng.standard_normal((n, 2))
        if trial % 3 == 0:
            series[rng.integers(0, n, size=3), 1 + rng.integers(0, 3)] = np.nan
        picks = np.sort(rng.integers(0, n, size=int(rng.integers(1, 12))))
        wps = series[picks, 1:4] + rng.choice([0.0, 0.5, 3.0], size=(picks.size, 3))
        wps[np.isnan(wps)] = -1.0
        wps[:, 2] = -np.abs(wps[:, 2]) - 1.0
        if trial % 5 == 0:
            wps = wps[::-1].copy()  # backwards: later waypoints already behind
        mission = MissionSpec(wps, waypoint_radius_m=float(rng.choice([0.5, 1.0, 2.0])))
        rows = _same(series, mission)
        assert len(rows) == picks.size
    assert math.isfinite(rows[0]["leg_time_s"] or 0.0)
