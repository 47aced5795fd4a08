"""Tests of the mission file readers, writers and the conversion to MissionSpec."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.missions import (
    GeoPoint,
    MissionFileError,
    MissionPlan,
    convert_plan,
    plan_from_waypoints_ned,
    read_mission_file,
    read_mission_text,
    read_plan,
    read_wpl,
    to_mission_spec,
    write_plan,
    write_waypoints_json,
    write_wpl,
)
from engine.survey import paper_long_survey_waypoints

DATA = Path(__file__).parents[1] / "data" / "missions"
#: Home for the MAVSDK sample, which has no home row (its first item, at ground level).
MAVSDK_HOME = GeoPoint(47.3978101, 8.5455380, 0.0)


def _read(name: str) -> MissionPlan:
    home = MAVSDK_HOME if name == "mavsdk_mission_planner_sample.txt" else None
    return read_mission_file(DATA / name, home=home)


def test_every_shared_file_is_covered():
    names = {p.name for p in DATA.iterdir() if p.name != "README.md"}
    assert names == set(LOADS) | set(REFUSED_AT_READ) | set(REFUSED_AT_CONVERT)


# name -> (items read, waypoints in the MissionSpec, return_to_start, land)
LOADS = {
    "ardupilot_copter_do_change_speed.txt": (9, 5, True, True),
    "ardupilot_copter_inf_loop.txt": (3, 2, True, True),
    "ardupilot_copter_mission.txt": (13, 8, True, True),
    "ardupilot_copter_parachute_mission.txt": (2, 1, True, True),
    "mavsdk_mission_planner_sample.txt": (4, 3, True, True),
    "qgc_MissionPlanner.waypoints.txt": (14, 11, False, True),
    "mavsdk_qgroundcontrol_sample_with_survey.plan": (13, 8, True, True),
    "mavsdk_qgroundcontrol_sample_with_survey_missing_items.plan": (9, 8, True, True),
    "qgc_SectionTest.plan": (5, 4, True, True),
}
REFUSED_AT_READ = {
    "ardupilot_empty.txt": (None, "items", "header but no mission items"),
    "mavsdk_qgroundcontrol_sample_without_mission.plan": (None, "mission", "no mission"),
}
# Read fine, but cannot be flown as written.
REFUSED_AT_CONVERT = {
    "dronekit_mpmission.txt": (6, 3, "alt_m", "484.0 m below home"),
    "qgc_ArduPilotSITL-ArduCopter.plan": (11, None, "mission.items[5].frame", "above terrain"),
}


@pytest.mark.parametrize("name", sorted(LOADS))
def test_real_file_loads(name):
    n_items, n_wps, rtl, land = LOADS[name]
    plan = _read(name)
    assert len(plan.items) == n_items
    spec = to_mission_spec(plan)
    assert spec.waypoints_ned_m.shape == (n_wps, 3)
    assert (spec.return_to_start, spec.land) == (rtl, land)


@pytest.mark.parametrize("name", sorted(REFUSED_AT_READ))
def test_real_file_refused_at_read(name):
    line, field, reason = REFUSED_AT_READ[name]
    with pytest.raises(MissionFileError) as err:
        _read(name)
    assert (err.value.line, err.value.field) == (line, field)
    assert reason in err.value.reason


@pytest.mark.parametrize("name", sorted(REFUSED_AT_CONVERT))
def test_real_file_refused_at_convert(name):
    n_items, line, field, reason = REFUSED_AT_CONVERT[name]
    plan = _read(name)
    assert len(plan.items) == n_items
    with pytest.raises(MissionFileError) as err:
        to_mission_spec(plan)
    assert (err.value.line, err.value.field) == (line, field)
    assert reason in str(err.value)


def test_mavsdk_sample_needs_a_home():
    with pytest.raises(MissionFileError) as err:
        read_mission_file(DATA / "mavsdk_mission_planner_sample.txt")
    assert err.value.line == 2 and err.value.field == "home"
    assert "NAV_TAKEOFF" in err.value.reason


def test_do_change_speed_values_and_positions():
    plan = _read("ardupilot_copter_do_change_speed.txt")
    assert plan.home == GeoPoint(-35.363262, 149.165237, 584.090027)
    spec = to_mission_spec(plan)
    assert spec.speeds_m_s.tolist() == [5.0, 5.0, 15.0, 10.0, 17.0]
    assert spec.waypoints_ned_m[0] == pytest.approx([0.0, 0.0, -20.0])
    # Line 4: -35.362656, 149.165072 at 20 m relative: 0.000606° N, 0.000165° W of home.
    assert spec.waypoints_ned_m[1] == pytest.approx([67.2, -15.0, -20.0], abs=0.1)
    assert spec.waypoints_ned_m[2, 2] == -14.0


def test_copter_mission_holds_and_warnings():
    plan = _read("ardupilot_copter_mission.txt")
    assert plan.items[1].lat_deg == -35.364652 and plan.items[1].alt_m == 20.0
    converted = convert_plan(plan)
    assert converted.spec.hold_s.tolist() == [0, 0, 35, 0, 1, 0, 0, 0]
    text = " ".join(converted.warnings)
    assert "CONDITION_YAW (line 5)" in text
    assert "DO_JUMP (line 14, to item 11, 3 repeats" in text
    assert "NAV_LOITER_TIME simulated as a 35 s hover" in text


def test_mission_planner_file_loiter_turns_land_and_jump_forever():
    converted = convert_plan(_read("qgc_MissionPlanner.waypoints.txt"))
    spec = converted.spec
    # LOITER_TURNS: 2 turns of 150 m at 5 m/s.
    assert spec.hold_s[6] == pytest.approx(2 * 2 * math.pi * 150 / 5)
    assert spec.speeds_m_s[-3:].tolist() == [15.0, 15.0, 15.0]
    # LAND at a location: fly there at the last altitude (25 m), then land.
    assert spec.waypoints_ned_m[-1, 2] == -25.0
    text = " ".join(converted.warnings)
    assert "forever" in text and "DO_LAND_START (line 13)" in text


def test_no_land_or_rtl_is_warned_and_configurable():
    plan = _read("ardupilot_copter_parachute_mission.txt")
    converted = convert_plan(plan, return_to_start=False, land=False)
    assert "no LAND or RTL" in " ".join(converted.warnings)
    assert "DO_PARACHUTE (line 4)" in " ".join(converted.warnings)
    assert (converted.spec.return_to_start, converted.spec.land) == (False, False)


def test_survey_items_and_visual_points_agree():
    full = to_mission_spec(_read("mavsdk_qgroundcontrol_sample_with_survey.plan"))
    rebuilt = _read("mavsdk_qgroundcontrol_sample_with_survey_missing_items.plan")
    assert "VisualTransectPoints" in rebuilt.warnings[0]
    assert np.allclose(to_mission_spec(rebuilt).waypoints_ned_m, full.waypoints_ned_m)
    assert np.all(full.waypoints_ned_m[:, 2] == -50.0)
    assert full.cruise_speed_m_s == 5.0  # the plan's hoverSpeed


def test_survey_rebuilt_from_polygon_when_no_points():
    doc = json.loads(
        (DATA / "mavsdk_qgroundcontrol_sample_with_survey_missing_items.plan").read_text()
    )
    del doc["mission"]["items"][1]["TransectStyleComplexItem"]["VisualTransectPoints"]
    plan = read_plan(json.dumps(doc))
    assert "rebuilt from its polygon" in plan.warnings[0]
    wps = to_mission_spec(plan).waypoints_ned_m
    # Angle 90° (east-west legs), spacing 25 m across a ~54 m N-S polygon: the outer lines
    # 12.5 m inside the edges, 29 m apart at most 25 m -> 3 legs (QGC itself flew 2).
    assert wps.shape == (6, 3)
    assert np.allclose(wps[0::2, 0], wps[1::2, 0])
    assert np.all(np.abs(wps[1::2, 1] - wps[0::2, 1]) > 25)
    assert np.diff(wps[0::2, 0]) == pytest.approx([-14.5, -14.5], abs=0.5)


def test_sitl_plan_with_terrain_height():
    plan = _read("qgc_ArduPilotSITL-ArduCopter.plan")
    converted = convert_plan(plan, terrain_amsl_m=584.0)
    z = converted.spec.waypoints_ned_m[:, 2]
    # takeoff 30, wp 60, AMSL 734 (150 above home), terrain 80, loiter 100, terrain 50,
    # spline 70, wp 15, land at a location (at 15 m).
    assert z.tolist() == [-30, -60, -150, -80, -100, -50, -70, -15, -15]
    assert converted.spec.speeds_m_s[2] == 10.0
    assert converted.spec.hold_s[4] == 30.0
    assert "DO_SET_ROI" in " ".join(converted.warnings)


@pytest.mark.parametrize("name", sorted(LOADS) + sorted(REFUSED_AT_CONVERT))
def test_round_trip_same_format(name):
    plan = _read(name)
    writer = write_plan if name.endswith(".plan") else write_wpl
    again = read_mission_text(writer(plan), home=plan.home if name.startswith("mavsdk_m") else None)
    assert again.home.lat_deg == pytest.approx(plan.home.lat_deg, abs=1e-7)
    assert again.home.alt_m == pytest.approx(plan.home.alt_m, abs=0.01)
    assert len(again.items) == len(plan.items)
    for a, b in zip(plan.items, again.items, strict=True):
        assert (a.command, a.alt_frame) == (b.command, b.alt_frame)
        assert (a.lat_deg is None) == (b.lat_deg is None)
        if a.lat_deg is not None:
            assert b.lat_deg == pytest.approx(a.lat_deg, abs=1e-7)
            assert b.lon_deg == pytest.approx(a.lon_deg, abs=1e-7)
        assert (b.alt_m or 0.0) == pytest.approx(a.alt_m or 0.0, abs=0.01)
        assert np.allclose(a.params, b.params, equal_nan=True)


def test_generated_survey_written_and_read_back():
    home = GeoPoint(50.06, 19.94, 220.0)
    wps = paper_long_survey_waypoints()
    plan = plan_from_waypoints_ned(wps, home=home, speeds_m_s=[5.0] * len(wps))
    for text in (write_wpl(plan), write_plan(plan), write_waypoints_json(plan)):
        spec = to_mission_spec(read_mission_text(text))
        assert np.max(np.abs(spec.waypoints_ned_m[1:] - wps)) < 0.01
        assert spec.waypoints_ned_m[0] == pytest.approx([0.0, 0.0, -30.0])
        assert spec.return_to_start and spec.land


def test_plain_json_ned_and_latlon():
    doc = {
        "fileType": "mission-energy-waypoints",
        "version": 1,
        "home": {"lat_deg": 47.0, "lon_deg": 8.0, "alt_m": 400.0},
        "end": "land",
        "waypoints": [
            {"north_m": 100.0, "east_m": 50.0, "down_m": -30.0, "hold_s": 4.0},
            {"lat_deg": 47.001, "lon_deg": 8.0, "alt_m": 20.0, "speed_m_s": 8.0},
        ],
    }
    spec = to_mission_spec(read_mission_text(json.dumps(doc)))
    assert spec.waypoints_ned_m[1] == pytest.approx([100.0, 50.0, -30.0], abs=0.01)
    assert spec.waypoints_ned_m[2] == pytest.approx([111.2, 0.0, -20.0], abs=0.1)
    assert spec.hold_s.tolist() == [0.0, 4.0, 0.0]
    assert (spec.return_to_start, spec.land) == (False, True)


HEADER = "QGC WPL 110\n"
HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t-35.36\t149.16\t584.0\t1\n"
WP_ROW = "1\t0\t3\t16\t0\t0\t0\t0\t-35.361\t149.16\t20.0\t1\n"


@pytest.mark.parametrize(
    ("text", "line", "field", "reason"),
    [
        ("", None, "file", "empty"),
        ("QGC WPL 100\n" + HOME_ROW, 1, "header", "expected 'QGC WPL 110'"),
        (HEADER + HOME_ROW + "1\t0\t3\t16\t0\t0\t0\n", 3, "row", "truncated: 7 fields"),
        (HEADER + HOME_ROW + WP_ROW.replace("20.0", "nan"), 3, "z (altitude)", "not a number"),
        (HEADER + HOME_ROW + WP_ROW.replace("-35.361", "200"), 3, "x/y", "latitude 200.0"),
        (HEADER + HOME_ROW + WP_ROW.replace("16", "abc", 1), 3, "row", "not a number"),
        (HEADER + HOME_ROW + WP_ROW.replace("\t3\t", "\t1\t", 1), 3, "frame", "MAV_FRAME 1"),
        (HEADER + HOME_ROW + WP_ROW * 100_000, None, "items", "limit of 10000"),
        ('{"fileType": "Something"}', None, "fileType", "unknown JSON schema"),
        ('{"fileType": "Plan", ', 1, "json", "Expecting"),
        ("<kml></kml>", 1, "file", "not a mission file"),
    ],
)
def test_bad_files_refused(text, line, field, reason):
    with pytest.raises(MissionFileError) as err:
        read_mission_text(text)
    assert err.value.line == line
    assert err.value.field.startswith(field)
    assert reason in err.value.reason
    if line is not None:
        assert str(err.value).startswith(f"line {line}: ")


def test_item_limit_is_configurable():
    text = HEADER + HOME_ROW + WP_ROW * 5
    assert len(read_wpl(text, max_items=5).items) == 5
    with pytest.raises(MissionFileError, match="limit of 4"):
        read_wpl(text, max_items=4)


def test_terrain_frame_needs_terrain_height():
    plan = read_wpl(HEADER + HOME_ROW + WP_ROW.replace("\t3\t", "\t10\t", 1))
    with pytest.raises(MissionFileError) as err:
        to_mission_spec(plan)
    assert err.value.line == 3 and err.value.field == "terrain_amsl_m"
    spec = to_mission_spec(plan, terrain_amsl_m=600.0)
    assert spec.waypoints_ned_m[0, 2] == pytest.approx(-36.0)  # 600 + 20 - 584


def test_loiter_unlim_ends_mission():
    rows = WP_ROW.replace("\t16\t", "\t17\t", 1) + WP_ROW.replace("1\t", "2\t", 1)
    converted = convert_plan(read_wpl(HEADER + HOME_ROW + rows))
    assert converted.spec.waypoints_ned_m.shape == (1, 3)
    assert (converted.spec.return_to_start, converted.spec.land) == (False, False)
    assert "loiter forever" in " ".join(converted.warnings)
    assert "1 items after line 3 (NAV_LOITER_UNLIM) ignored" in converted.warnings


@pytest.mark.parametrize("kind", ["CorridorScan", "StructureScan"])
def test_unsupported_complex_item_names_index(kind):
    doc = json.loads((DATA / "qgc_SectionTest.plan").read_text())
    doc["mission"]["items"].insert(2, {"type": "ComplexItem", "complexItemType": kind})
    with pytest.raises(MissionFileError) as err:
        read_plan(json.dumps(doc))
    assert err.value.field == "mission.items[2]"
    assert kind in err.value.reason
