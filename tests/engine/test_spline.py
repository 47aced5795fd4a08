"""ArduCopter 4.x spline legs (engine.spline, engine.navigation.plan_arducopter)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import engine.spline as sp
from app.missions import convert_plan, read_mission_text, read_plan
from engine.errors import InvalidParameterError
from engine.mission import MissionSpec
from engine.nav_legs import mission_legs
from engine.navigation import plan_arducopter, plan_legacy, plan_px4
from engine.presets import M690A
from engine.spline import LATERAL_ACCEL_SCALER, hermite, spline_legs

DATA = Path(__file__).parents[1] / "data" / "missions"
SQUARE = [[0, 0, -20], [50, 0, -20], [50, 50, -20], [0, 50, -20], [0, 0, -20]]
VEH = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))


def _mission(points: list[list[float]], spline: list[bool] | None, **kw: object) -> MissionSpec:
    return MissionSpec(np.array(points, dtype=float), cruise_speed_m_s=8.0, takeoff=False,
                       return_to_start=False, land=False,
                       spline=None if spline is None else np.array(spline), **kw)  # type: ignore[arg-type]  # fmt: skip


def _paths(m: MissionSpec):  # type: ignore[no-untyped-def]
    legs = mission_legs(m, VEH.autopilot, VEH.gravity_m_s2)
    return spline_legs(m, legs, VEH.autopilot, VEH.gravity_m_s2)


def test_spline_passes_its_waypoints_along_the_tangent_rule() -> None:
    m = _mission(SQUARE, [False, False, True, True, False])
    _, paths = _paths(m)
    assert sorted(paths) == [1, 2]  # the legs ending at waypoints 2 and 3
    w = np.array(SQUARE, dtype=float)
    for i, p in paths.items():
        assert np.allclose(p.pos[0], w[i]) and np.allclose(p.pos[-1], w[i + 1])
        # Leaving waypoint i + 1 parallel to (next destination - this origin) before a spline,
        # to the next straight leg otherwise (AC_WPNav::set_spline_destination).
        want = w[i + 2] - w[i] if i == 1 else w[i + 2] - w[i + 1]
        d = p.pos[-1] - p.pos[-3]
        cos = d @ want / (np.linalg.norm(d) * np.linalg.norm(want))
        assert cos > 0.999, (i, d, want)
    # The first spline starts after a straight leg flown through: along that leg (+x), moving.
    d0 = paths[1].pos[3] - paths[1].pos[0]
    assert d0[0] > 0 and abs(d0[1]) < 1e-2 * d0[0]  # within 0.6 deg (the curve bends at once)
    assert paths[1].speed[0] > 1.0


def test_spline_speed_respects_lateral_accel_and_wpnav_speed() -> None:
    m = _mission(SQUARE, [False, True, True, True, False])
    _, paths = _paths(m)
    ap = VEH.autopilot
    worst = 0.0
    for p in paths.values():
        pos, t = p.pos, p.times
        v = np.gradient(pos, t, axis=0)
        a = np.gradient(v, t, axis=0)
        sp = np.linalg.norm(v, axis=1)
        assert p.speed.max() <= 8.0 + 1e-9  # WPNAV_SPEED (the cruise speed here)
        inner = slice(5, -5)
        cross = np.linalg.norm(np.cross(v, a), axis=1)
        radius = sp[inner] ** 3 / np.maximum(cross[inner], 1e-12)
        limit = np.sqrt(LATERAL_ACCEL_SCALER * ap.max_accel_m_s2 * radius)
        worst = max(worst, float(np.max(sp[inner] / limit)))
    # The speed changes by at most 0.5 WPNAV_ACCEL per second (SplineCurve), so it may lag a
    # falling limit a little: 5 % tolerance.
    assert worst < 1.05
    assert worst > 0.9  # the curvature limit is reached on these 90-degree turns


def test_collinear_spline_is_the_straight_line_and_a_square_is_longer() -> None:
    line = [[0, 0, -20], [40, 0, -20], [80, 0, -20]]
    straight = plan_arducopter(_mission(line, None), VEH)
    spl = plan_arducopter(_mission(line, [False, True, True]), VEH)
    assert np.allclose(spl.route[:, 1], 0.0, atol=1e-9)
    assert abs(_length(spl.route) - 80.0) < 0.05
    sq_s = plan_arducopter(_mission(SQUARE, None), VEH)
    sq_c = plan_arducopter(_mission(SQUARE, [False, True, True, True, False]), VEH)
    # A curve through the corners is at least the polygon (200 m); the S-curve cuts them.
    assert _length(sq_s.route) < 200.0 < _length(sq_c.route)
    assert sq_c.duration_s > sq_s.duration_s
    assert sq_c.duration_s > _length(sq_c.route) / 8.0
    assert straight.duration_s > 80.0 / 8.0


def _length(route: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(route[:, :3], axis=0), axis=1).sum())


def test_no_spline_and_other_models_unchanged() -> None:
    flat = _mission(SQUARE, None)
    off = _mission(SQUARE, [False] * 5)
    on = _mission(SQUARE, [False, True, True, True, False])
    assert np.array_equal(plan_arducopter(flat, VEH).route, plan_arducopter(off, VEH).route)
    for plan in (plan_legacy, plan_px4):
        assert np.array_equal(plan(flat, VEH).route, plan(on, VEH).route)


def test_joins_carry_the_speed() -> None:
    m = _mission(SQUARE, [False, True, False, True, False])
    legs, paths = _paths(m)
    # straight leg 1 between two splines: starts and ends moving, continuous with them
    p1 = legs[1].profile
    v_start, v_end = float(p1.at(0.0)[1]), float(p1.at(p1.duration_s)[1])
    assert v_start > 1.0 and v_end > 1.0
    assert abs(v_start - paths[0].end_speed) < 0.05 * v_start
    assert abs(p1.at(p1.duration_s)[2] - legs[1].length_m) < 1e-6
    route = plan_arducopter(m, VEH).route
    step = np.linalg.norm(np.diff(route[:, :3], axis=0), axis=1)
    assert step.max() < 8.0 * 0.1 + 1e-3  # no jump where pieces meet (one would be metres)


def test_hermite_scaling_and_stop_ends() -> None:
    c = hermite(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 10.0, 0]), np.zeros(3))
    assert np.allclose(c[1], [0, 4.0, 0])  # |V0| + |V1| scaled to 4 |P1 - P0|
    m = _mission([[0, 0, -20], [30, 10, -20]], [False, True])
    _, paths = _paths(m)
    assert paths[0].speed[0] == 0.0 and paths[0].end_speed < 0.5  # rest to a stop (last step)


def test_spline_flag_codec_and_bad_input() -> None:
    m = _mission(SQUARE, [False, True, True, True, False])
    d = m.to_dict()
    assert d["spline"] == [False, True, True, True, False]
    back = MissionSpec.from_dict(d)
    assert back.spline is not None and back.spline.tolist() == d["spline"]
    old = {k: v for k, v in d.items() if k != "spline"}
    assert MissionSpec.from_dict(old).spline is None
    with pytest.raises(InvalidParameterError) as e:
        MissionSpec.from_dict({**d, "spline": [False, 1, True, True, False]})
    assert e.value.field == "spline[1]"
    with pytest.raises(InvalidParameterError) as e:
        _mission(SQUARE, [True, False])
    assert e.value.field == "spline"
    with pytest.raises(InvalidParameterError) as e:
        MissionSpec(np.array(SQUARE, float), spline=np.array([0, 2, 0, 0, 0]))
    assert e.value.field == "spline[1]"


def test_real_plan_file_with_a_spline_waypoint() -> None:
    plan = read_plan((DATA / "qgc_ArduPilotSITL-ArduCopter.plan").read_text())
    conv = convert_plan(plan, terrain_amsl_m=584.0)
    spec = conv.spec
    assert spec.spline is not None and spec.spline.sum() == 1
    j = int(np.flatnonzero(spec.spline)[0])
    assert any("flown on a spline by the ArduCopter 4.x model" in w for w in conv.warnings)
    spl = plan_arducopter(spec, VEH)
    flat = plan_arducopter(replace(spec, spline=None), VEH)
    assert not np.array_equal(spl.route, flat.route)
    wp = spec.waypoints_ned_m[j]
    miss = np.linalg.norm(spl.route[:, :3] - wp, axis=1).min()
    assert miss < 8.0 * 0.1  # passes through it (within one sample at cruise speed)
    assert math.isfinite(spl.duration_s) and spl.duration_s > 0.0


WPL = """QGC WPL 110
0\t1\t0\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t584.0\t1
1\t0\t3\t22\t0\t0\t0\t0\t0\t0\t20\t1
2\t0\t3\t16\t0\t0\t0\t0\t-35.3628\t149.1652370\t20\t1
3\t0\t3\t82\t0\t0\t0\t0\t-35.3628\t149.1658\t20\t1
4\t0\t3\t82\t0\t0\t0\t0\t-35.3632620\t149.1658\t20\t1
5\t0\t3\t16\t0\t0\t0\t0\t-35.3632620\t149.1652370\t20\t1
6\t0\t3\t21\t0\t0\t0\t0\t0\t0\t0\t1
"""


def test_wpl_spline_items_set_the_flag_and_fly_longer() -> None:
    conv = convert_plan(read_mission_text(WPL))
    spec = conv.spec
    assert spec.spline is not None
    assert spec.spline.tolist() == [False, False, True, True, False]
    assert spec.source_indices is not None and spec.source_indices[spec.spline].tolist() == [3, 4]
    assert sum("flown on a spline" in w for w in conv.warnings) == 2
    spl = plan_arducopter(spec, VEH)
    flat = plan_arducopter(replace(spec, spline=None), VEH)
    assert _length(spl.route) > _length(flat.route) and spl.duration_s > flat.duration_s


def test_long_spline_coarser_step_flies_the_same(monkeypatch: pytest.MonkeyPatch) -> None:
    pts = [[0, 0, -30], [3000, 0, -30], [3000, 3000, -30], [6000, 3500, -30]]
    m = _mission(pts, [False, False, True, False])
    assert sp.spline_step_s(4242.0, 8.0) > 5.0 * sp.SPLINE_DT_S
    coarse = _paths(m)[1][1]
    monkeypatch.setattr(sp, "MAX_STEPS", 10**9)  # every leg at 400 Hz
    fine = _paths(m)[1][1]
    assert fine.times[1] == sp.SPLINE_DT_S and coarse.times[1] > fine.times[1]
    assert abs(coarse.duration_s - fine.duration_s) < 1e-3 * fine.duration_s
    grid = np.linspace(0.0, fine.duration_s, 200)
    assert np.max(np.linalg.norm(coarse.disp(grid) - fine.disp(grid), axis=1)) < 1.0
