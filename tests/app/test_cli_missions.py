"""``mission-energy predict MISSION_FILE`` in local mode: real files, the manoeuvre table."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from app.cli import main, parse_home
from app.missions import GeoPoint, convert_plan, read_mission_file
from engine.api import SimOptions, WindSpec, simulate
from engine.presets import M690A

DATA = Path(__file__).parents[1] / "data" / "missions"


def engine_energy(path: Path, home: GeoPoint | None = None, wind: WindSpec | None = None) -> float:
    spec = convert_plan(read_mission_file(path, home=home), name=path.stem).spec
    return simulate(spec, M690A, wind or WindSpec(), SimOptions(dt_s=0.01)).energy_j


@pytest.mark.parametrize(
    "name",
    ["ardupilot_copter_do_change_speed.txt", "qgc_MissionPlanner.waypoints.txt",
     "mavsdk_qgroundcontrol_sample_with_survey.plan"],
)  # fmt: skip
def test_predict_mission_file_json_equals_engine(name, capsys):
    assert main(["predict", str(DATA / name), "--fast", "--wind", "4@225", "--format", "json"]) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    wind = WindSpec(4.0, math.radians(225.0))
    assert out["summary"]["energy_j"] == engine_energy(DATA / name, wind=wind)
    m = out["manoeuvres"]
    total_j = sum(c["total_energy_j"] for c in m["classes"])
    assert total_j == pytest.approx(out["summary"]["energy_j"])
    assert out["warnings"] == [w.removeprefix("warning: ") for w in captured.err.splitlines()]


def test_predict_waypoints_suffix_and_table_with_manoeuvres(tmp_path, capsys):
    path = tmp_path / "copter.waypoints"
    path.write_bytes((DATA / "ardupilot_copter_mission.txt").read_bytes())
    assert main(["predict", str(path), "--fast"]) == 0
    captured = capsys.readouterr()
    lines = captured.out.splitlines()
    head = next(i for i, ln in enumerate(lines) if ln.startswith("manoeuvre"))
    assert lines[head].split()[:3] == ["manoeuvre", "n", "total"]
    rows = {ln.split()[0]: ln.split() for ln in lines[head + 1 :]}
    assert {"takeoff", "hover", "descent", "all"} <= set(rows)
    assert rows["hover"][1] == "2"
    energy_j = float(next(ln.split()[1] for ln in lines if ln.startswith("energy_j ")))
    assert float(rows["all"][2]) == pytest.approx(energy_j / 1000.0, abs=6e-4)
    assert "warning: not simulated: CONDITION_YAW (line 5)" in captured.err


def test_predict_file_without_home_takes_home_option(capsys):
    path = DATA / "mavsdk_mission_planner_sample.txt"
    assert main(["predict", str(path), "--fast"]) == 2
    assert "line 2: home:" in capsys.readouterr().err
    argv = ["predict", str(path), "--fast", "--home", "47.3978101,8.5455380", "--format", "json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["energy_j"] == engine_energy(path, GeoPoint(47.3978101, 8.5455380))


def test_predict_bad_files_exit_2_with_line_and_reason(tmp_path, capsys):
    assert main(["predict", str(DATA / "dronekit_mpmission.txt"), "--fast"]) == 2
    assert "MISSION_FILE: line 3: alt_m:" in capsys.readouterr().err
    bad = tmp_path / "cut.txt"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\n")
    assert main(["predict", str(bad), "--fast"]) == 2
    assert "line 2" in capsys.readouterr().err
    plan = DATA / "qgc_ArduPilotSITL-ArduCopter.plan"
    assert main(["predict", str(plan), "--fast"]) == 2
    assert "terrain" in capsys.readouterr().err
    assert main(["predict", str(plan), "--fast", "--terrain-amsl", "584", "--format", "json"]) == 0


def test_parse_home():
    assert parse_home("47.39,8.54,488") == {"lat_deg": 47.39, "lon_deg": 8.54, "alt_m": 488.0}
    assert parse_home("-35.3,149.1")["alt_m"] == 0.0
    with pytest.raises(Exception, match="LAT,LON"):
        parse_home("47.39")


def test_predict_spline_warning_names_the_vehicles_navigation_model(tmp_path, capsys):
    # The plan's item 8 is a NAV_SPLINE_WAYPOINT: straight under the default follower (said so,
    # naming it), flown as a spline by the ArduCopter 4.x model (no warning about it).
    path = DATA / "qgc_ArduPilotSITL-ArduCopter.plan"
    args = ["predict", str(path), "--terrain-amsl", "584", "--fast", "--format", "json"]
    assert main(args) == 0
    warnings = json.loads(capsys.readouterr().out)["warnings"]
    assert "mission.items[8]: spline waypoint flown as a straight leg by the 'lookahead' " \
        "navigation model (only 'arducopter' flies splines)" in warnings
    vehicle = tmp_path / "arducopter.json"
    params = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
    vehicle.write_text(json.dumps(params.to_dict()))
    assert main([*args, "--vehicle", str(vehicle)]) == 0
    warnings = json.loads(capsys.readouterr().out)["warnings"]
    assert not any("spline" in w for w in warnings), warnings
