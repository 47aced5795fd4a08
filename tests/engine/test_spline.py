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


# --- the S-curve's end speeds at a join, in closed form (SCurve::calculate_path) ----------

#: WPNAV_ACCEL, WPNAV_JERK and the snap of the defaults (tj = 0.3 s).
ACC, JERK = 2.5, 1.0
SNAP = JERK * math.pi / (2.0 * 0.3)


def _built(v0: float, change: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """Distance, end speed and peak |acceleration| of a speed change built segment by
    segment (the profile's own integrals, not the closed form)."""
    from engine.scurve import Profile, _Builder

    b = _Builder()
    b.v = v0
    b.pulses(*change, 1.0)
    rows = np.array(b.rows).reshape(-1, 7)
    prof = Profile(length_m=b.s, speed_m_s=b.v, t0=rows[:, 0], dur=rows[:, 1],
                   kind=rows[:, 2].astype(np.int64), jerk=rows[:, 3], a0=rows[:, 4],
                   v0=rows[:, 5], s0=rows[:, 6], accel_end_s=b.t, decel_start_s=b.t,
                   duration_s=b.t)  # fmt: skip
    a = prof.at(np.linspace(0.0, b.t, 4001))[0]
    return b.s, b.v, float(np.abs(a).max())


@pytest.mark.parametrize(("v0", "vm", "length", "case"), [
    (3.0, 5.0, 50.0, "speed, jerk-limited"),
    (1.0, 9.0, 200.0, "speed, at WPNAV_ACCEL"),
    (1.0, 10.0, 30.0, "length, at WPNAV_ACCEL"),
    (1.0, 10.0, 15.0, "length, jerk-limited"),
    (4.9, 5.0, 50.0, "one pulse pair, jerk lowered"),
    (5.0, 8.0, 6.0, "no room"),
])  # fmt: skip
def test_speed_change_is_the_firmwares_closed_form(v0: float, vm: float, length: float,
                                                   case: str) -> None:  # fmt: skip
    """Each branch of SCurve::calculate_path from a non-zero speed: the change reaches
    ``vm`` exactly where the speed limits it and covers ``length`` exactly where the length
    does, never more, within WPNAV_ACCEL and the jerk; and its times are the firmware's
    closed forms (pulse tj = J pi / (2 S); A from A^2 / J + A tj = dv on the jerk-limited
    speed case, t4 = dv / A - R at the acceleration limit, the length's quadratic in t4 and
    cubic in A, Jm = A / tj for one pulse pair)."""
    from engine.scurve import speed_change

    jm, tj, t2, t4 = speed_change(v0, vm, length, ACC, JERK, SNAP)
    dist, v_end, a_max = _built(v0, (jm, tj, t2, t4))
    if case == "no room":  # 4 v0 tj >= length: the firmware makes no change
        assert (jm, tj, t2, t4) == (0.0, 0.0, 0.0, 0.0) and dist == 0.0
        return
    a = jm * (tj + t2)  # the constant acceleration reached
    ramp = 2.0 * tj + t2
    assert tj == pytest.approx(0.3)
    assert a <= ACC * (1 + 1e-12) and a_max <= a * (1 + 1e-9) and jm <= JERK * (1 + 1e-12)
    assert dist <= length * (1 + 1e-12) and v_end <= vm * (1 + 1e-12)
    if case.startswith("speed"):
        assert v_end == pytest.approx(vm, abs=1e-9) and dist < length
    if case == "speed, jerk-limited":
        assert t4 == 0.0
        assert a == pytest.approx(0.5 * JERK * (-tj + math.sqrt(tj * tj + 4 * (vm - v0) / JERK)))
    if case == "speed, at WPNAV_ACCEL":
        assert a == pytest.approx(ACC) and t4 == pytest.approx((vm - v0) / ACC - ramp)
    if case.startswith("length"):
        assert dist == pytest.approx(length, rel=1e-9) and v_end < vm
        # D = (v0 + dv / 2)(2 R + t4) with dv = A (R + t4)
        assert (v0 + 0.5 * a * (ramp + t4)) * (2 * ramp + t4) == pytest.approx(length, rel=1e-9)
    if case == "length, at WPNAV_ACCEL":
        assert a == pytest.approx(ACC) and t4 > 0.0
    if case == "length, jerk-limited":
        assert t4 == 0.0 and a < ACC and 2 * v0 * ramp + a * ramp**2 == pytest.approx(length)
    if case == "one pulse pair, jerk lowered":
        # (vm - v0) / (2 tj) < J tj: tj kept, Jm = A / tj, no constant parts
        assert t2 == t4 == 0.0 and jm == pytest.approx((vm - v0) / (2 * tj) / tj)
        assert v_end == pytest.approx(vm, abs=1e-12)


def test_join_profile_starts_and_ends_at_the_join_speeds() -> None:
    """SCurve::set_origin_speed_max / set_destination_speed_max on a straight leg: the leg
    starts at the origin speed and ends at the destination speed exactly, covers its length
    exactly, stays within the rest-to-rest peak; from and to rest it is the rest-to-rest
    profile itself; where half the leg is too short to slow to the join speed it ends at the
    lowest speed that fits, still exactly at the destination."""
    from engine.scurve import join_profile, leg_profile

    rest = leg_profile(100.0, 5.0, ACC, JERK, SNAP)
    same = join_profile(100.0, 5.0, ACC, JERK, SNAP, 0.0, 0.0)
    assert same is rest or np.array_equal(same.t0, rest.t0)
    for v_in, v_out, length in ((3.0, 0.0, 100.0), (0.0, 3.0, 100.0), (3.0, 2.0, 100.0),
                                (1.0, 4.5, 20.0), (4.0, 4.0, 8.0)):  # fmt: skip
        p = join_profile(length, 5.0, ACC, JERK, SNAP, v_in, v_out)
        peak = leg_profile(length, 5.0, ACC, JERK, SNAP).speed_m_s
        a, v, s = p.at(np.linspace(0.0, p.duration_s, 20001))
        assert v[0] == pytest.approx(min(v_in, peak), abs=1e-12)
        assert s[-1] == pytest.approx(length, abs=1e-9)
        assert np.all(np.diff(s) >= -1e-12) and v.max() <= peak * (1 + 1e-9)
        assert np.abs(a).max() <= ACC * (1 + 1e-9)
        if (v_in, v_out) != (4.0, 4.0):
            assert v[-1] == pytest.approx(min(v_out, p.speed_m_s), abs=1e-9)
    # 8 m at 4 m/s in and out: the peak over 8 m is below 4 (so 4 in is capped to it), and
    # the way down to the capped speed needs no room: it ends where it started.
    short = join_profile(8.0, 5.0, ACC, JERK, SNAP, 4.0, 4.0)
    peak = leg_profile(8.0, 5.0, ACC, JERK, SNAP).speed_m_s
    assert float(short.at(0.0)[1]) == pytest.approx(peak)
    assert float(short.at(short.duration_s)[1]) == pytest.approx(peak, abs=1e-9)
    # A 50 m leg from 6 m/s that cannot slow from its 8 m/s peak to 3 m/s in 25 m: the
    # firmware's shortened change would run past the waypoint; here it ends above 3 m/s.
    p = join_profile(50.0, 8.0, ACC, JERK, SNAP, 6.0, 3.0)
    end = p.at(p.duration_s)
    assert float(end[1]) > 3.5 and float(end[2]) == pytest.approx(50.0, abs=1e-9)
