"""Mission files, survey specs and per-manoeuvre energies through the real app and worker."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.missions import GeoPoint, convert_plan, read_mission_file, write_wpl
from app.missions import plan_from_waypoints_ned as plan_from_ned
from engine.api import SimOptions, WindSpec, simulate
from engine.mission import MissionSpec
from engine.presets import M690A
from engine.survey import (
    Camera,
    camera_track_spacing_m,
    creeping_line,
    expanding_square,
    fly_patterns,
    parallel_track,
    sector_search,
)

pytestmark = pytest.mark.asyncio(loop_scope="module")

DATA = Path(__file__).parents[1] / "data" / "missions"
FAST = {"dt_s": 0.01, "output_rate_hz": 5.0}
ENGINE_FAST = SimOptions(dt_s=0.01, output_rate_hz=5.0)
PROBLEM = "application/problem+json"


async def upload(service, path_or_name, data=None, *, options=None, request=None):
    name = path_or_name if data is not None else Path(path_or_name).name
    data = data if data is not None else Path(path_or_name).read_bytes()
    form = {"request": json.dumps(request or {"options": FAST}),
            "mission_options": json.dumps(options or {})}  # fmt: skip
    return await service.client.post("/v1/predictions/upload?wait=true",
                                     files={"file": (name, data)}, data=form)  # fmt: skip


def expected_energy(path: Path, home: GeoPoint | None = None, **convert) -> float:
    converted = convert_plan(read_mission_file(path, home=home), name=path.stem, **convert)
    return simulate(converted.spec, M690A, WindSpec(), ENGINE_FAST).energy_j


def check_manoeuvres(job: dict) -> dict:
    m = job["result"]["manoeuvres"]
    assert m["method"] == "leg"
    total = sum(c["total_energy_j"] for c in m["classes"])
    assert total == pytest.approx(job["result"]["summary"]["energy_j"], rel=1e-9)
    assert sum(s["energy_j"] for s in m["segments"]) == pytest.approx(total, rel=1e-9)
    return {c["name"]: c["count"] for c in m["classes"]}


@pytest.mark.parametrize(
    "name",
    ["ardupilot_copter_mission.txt", "ardupilot_copter_do_change_speed.txt",
     "qgc_MissionPlanner.waypoints.txt", "mavsdk_qgroundcontrol_sample_with_survey.plan",
     "qgc_SectionTest.plan"],
)  # fmt: skip
async def test_real_mission_file_upload_flies_as_the_engine(service, name):
    r = await upload(service, DATA / name)
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["status"] == "succeeded", job["error"]
    assert job["result"]["summary"]["energy_j"] == expected_energy(DATA / name)
    assert job["request"]["file"]["filename"] == name
    assert job["request"]["file"]["format"] == ("plan" if name.endswith(".plan") else "wpl")
    counts = check_manoeuvres(job)
    assert counts["takeoff"] == 1 and counts["descent"] == 1


async def test_upload_returns_the_readers_warnings_and_source_items(service):
    r = await upload(service, DATA / "ardupilot_copter_mission.txt")
    job = r.json()
    assert any(w.startswith("not simulated: CONDITION_YAW (line 5)") for w in job["warnings"])
    assert any("NAV_LOITER_TIME simulated as a 35 s hover" in w for w in job["warnings"])
    assert job["warnings"] == job["request"]["file"]["warnings"]
    # The 35 s NAV_LOITER_TIME (item 4, no position: where item 2 left the vehicle, so the
    # route keeps it as item 2's hold) and the 1 s delay of item 6 are the hover segments,
    # each within two output samples (0.2 s each) of its time.
    hover = {s["source_index"]: s["duration_s"]
             for s in job["result"]["manoeuvres"]["segments"] if s["name"] == "hover"}  # fmt: skip
    assert hover == {2: pytest.approx(35.0, abs=0.41), 6: pytest.approx(1.0, abs=0.41)}


async def test_waypoints_suffix_and_written_survey_file(service, tmp_path):
    home = GeoPoint(52.2297, 21.0122, 100.0)
    region = np.array([[0.0, 0.0], [0.0, 120.0], [60.0, 120.0], [60.0, 0.0]])
    wps = creeping_line(region, alt_m=25.0, spacing_m=20.0)
    path = tmp_path / "survey.waypoints"
    path.write_text(write_wpl(plan_from_ned(wps, home=home)), encoding="utf-8")
    r = await upload(service, path)
    job = r.json()
    assert job["status"] == "succeeded", r.text
    assert job["result"]["summary"]["energy_j"] == expected_energy(path)
    counts = check_manoeuvres(job)
    assert counts["leg_ns"] == len(wps) // 2 and counts["turn"] == len(wps) // 2 - 1


async def test_plain_json_waypoints_by_latlon_and_ned(service):
    doc = {"fileType": "mission-energy-waypoints", "version": 1,
           "home": {"lat_deg": 47.39, "lon_deg": 8.54, "alt_m": 488.0}, "speed_m_s": 4.0,
           "waypoints": [
               {"lat_deg": 47.3905, "lon_deg": 8.54, "alt_m": 20.0},
               {"north_m": 55.6, "east_m": 40.0, "down_m": -20.0, "hold_s": 3.0}]}  # fmt: skip
    r = await upload(service, "wps.json", json.dumps(doc).encode())
    job = r.json()
    assert job["status"] == "succeeded", r.text
    assert job["request"]["file"]["format"] == "json"
    # NAV_TAKEOFF to 20 m above home, then the two waypoints (0.0005° of latitude: 55.6 m).
    wps = job["request"]["mission"]["waypoints_ned_m"]
    assert wps[0] == pytest.approx([0.0, 0.0, -20.0])
    assert wps[1] == pytest.approx([55.6, 0.0, -20.0], abs=0.05)
    assert wps[2] == pytest.approx([55.6, 40.0, -20.0])
    assert "hover" in check_manoeuvres(job)


async def test_file_without_home_needs_mission_options_home(service):
    path = DATA / "mavsdk_mission_planner_sample.txt"
    r = await upload(service, path)
    assert r.status_code == 422 and r.headers["content-type"] == PROBLEM
    err = r.json()["errors"][0]
    assert err["field"] == "file" and err["message"].startswith("line 2: home:")
    assert "mission_options.home" in err["message"]
    home = {"lat_deg": 47.3978101, "lon_deg": 8.5455380, "alt_m": 0.0}
    r = await upload(service, path, options={"home": home})
    assert r.json()["status"] == "succeeded", r.text
    assert r.json()["result"]["summary"]["energy_j"] == expected_energy(
        path, GeoPoint(47.3978101, 8.5455380, 0.0))


async def test_terrain_frame_needs_terrain_height(service):
    path = DATA / "qgc_ArduPilotSITL-ArduCopter.plan"
    r = await upload(service, path)
    assert r.status_code == 422
    message = r.json()["errors"][0]["message"]
    assert "mission.items[5]" in message and "mission_options.terrain_amsl_m" in message
    r = await upload(service, path, options={"terrain_amsl_m": 584.0})
    job = r.json()
    assert job["status"] == "succeeded", r.text
    assert job["result"]["summary"]["energy_j"] == expected_energy(path, terrain_amsl_m=584.0)
    assert "mission.items[8]: spline waypoint flown as a straight leg by the 'lookahead' " \
        "navigation model (only 'arducopter' flies splines)" in job["warnings"]
    # Under the ArduCopter 4.x model the spline is flown: no warning about it.
    params = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
    r = await upload(service, path, options={"terrain_amsl_m": 584.0},
                     request={"options": FAST, "vehicle": {"params": params.to_dict()}})
    job = r.json()
    assert job["status"] == "succeeded", r.text
    assert not any("spline" in w for w in job["warnings"]), job["warnings"]
    conv = convert_plan(read_mission_file(path), name=path.stem, terrain_amsl_m=584.0)
    spline = simulate(conv.spec, params, WindSpec(), ENGINE_FAST).energy_j
    straight = simulate(replace(conv.spec, spline=None), params, WindSpec(), ENGINE_FAST).energy_j
    assert job["result"]["summary"]["energy_j"] == spline != straight


BAD_WPL = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.36\t149.16\t582\t1\n"


@pytest.mark.parametrize(
    ("name", "data", "needle"),
    [
        ("dronekit_mpmission.txt", None, "line 3: alt_m: 100 m (amsl) is 484.0 m below home"),
        ("ardupilot_empty.txt", None, "no mission items"),
        ("cut.waypoints", BAD_WPL + "1\t0\t3\t16\t0\t0\t0\n", "line 3"),
        ("nan.txt", BAD_WPL + "1\t0\t3\t16\t0\t0\t0\t0\tnan\t149.1\t20\t1\n", "line 3"),
        ("far.txt", BAD_WPL + "1\t0\t3\t16\t0\t0\t0\t0\t200\t149.1\t20\t1\n", "latitude 200"),
        ("header.txt", "QGC WPL 120\n", "line 1: header"),
        ("bad.plan", "{\"fileType\": \"Plan\", ", "json"),
        ("m.plan", "{}", "fileType"),
        ("mission.kml", "<kml/>", "unsupported file type '.kml'"),
    ],
)  # fmt: skip
async def test_bad_mission_files_are_422_naming_line_and_reason(service, name, data, needle):
    raw = (DATA / name).read_bytes() if data is None else data.encode()
    r = await upload(service, name, raw)
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == PROBLEM
    err = r.json()["errors"][0]
    assert err["field"] == "file"
    assert needle in err["message"]


async def test_too_many_items_is_422_and_too_many_bytes_413(service):
    def rows(n):
        return "".join(f"{i}\t0\t3\t16\t0\t0\t0\t0\t-35.36\t149.16\t20\t1\n"
                       for i in range(1, n + 1))  # fmt: skip

    r = await upload(service, "many.txt", (BAD_WPL + rows(10_001)).encode())
    assert r.status_code == 422
    assert "limit of 10000" in r.json()["errors"][0]["message"]
    r = await upload(service, "huge.txt", (BAD_WPL + rows(100_000)).encode())
    assert r.status_code == 413 and r.headers["content-type"] == PROBLEM


async def test_bad_mission_options_name_the_field(service):
    r = await upload(service, DATA / "qgc_SectionTest.plan", options={"cruise_speed_m_s": -1})
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "mission_options.cruise_speed_m_s"


REGION = [[0.0, 0.0], [0.0, 150.0], [60.0, 150.0], [60.0, 0.0]]


def survey_body(**mission):
    return {"mission": {"type": "survey", "alt_m": 20.0, **mission}, "options": FAST}


def engine_survey_waypoints(spacing):
    region = np.array(REGION)
    creeping = creeping_line(region, alt_m=20.0, spacing_m=spacing, edge_inset_m=0.0)
    corner = int(np.argmin(np.linalg.norm(region - creeping[-1, :2], axis=1)))
    parallel = parallel_track(np.roll(region, -corner, axis=0), alt_m=20.0, spacing_m=spacing,
                              edge_inset_m=0.0)  # fmt: skip
    return creeping, parallel, fly_patterns([creeping, parallel])


async def test_survey_spec_flies_both_patterns_and_reports_manoeuvres(service):
    body = survey_body(region_ned_m=REGION, spacing_m=25.0, edge_inset_m=0.0)
    r = await service.client.post("/v1/predictions?wait=true", json=body)
    assert r.status_code == 200, r.text
    job = r.json()
    assert job["warnings"] == [] and "file" not in job["request"]
    creeping, parallel, wps = engine_survey_waypoints(25.0)
    expected = simulate(MissionSpec(wps), M690A, WindSpec(), ENGINE_FAST)
    assert job["result"]["summary"]["energy_j"] == expected.energy_j
    counts = check_manoeuvres(job)
    assert counts["leg_ns"] == len(creeping) // 2 == 7
    assert counts["leg_ew"] == len(parallel) // 2 == 4
    assert counts["turn"] == 6 + 3 and counts["return"] == 1


async def test_survey_by_latlon_with_a_camera(service):
    home = {"lat_deg": 52.2297, "lon_deg": 21.0122, "alt_m": 100.0}
    corners = [(0.0, 0.0), (0.0, 0.0015), (0.0006, 0.0015), (0.0006, 0.0)]
    region = [{"lat_deg": home["lat_deg"] + a, "lon_deg": home["lon_deg"] + b} for a, b in corners]
    camera = {"sensor_width_mm": 13.2, "focal_length_mm": 8.8, "side_overlap": 0.6}
    body = survey_body(region=region, home=home, camera=camera, patterns=["parallel_track"])
    r = await service.client.post("/v1/predictions?wait=true", json=body)
    job = r.json()
    assert job["status"] == "succeeded", r.text
    spacing = camera_track_spacing_m(Camera(13.2, 8.8, 0.6), alt_m=20.0)
    assert spacing == pytest.approx(12.0)
    north_m = 0.0006 * math.pi / 180.0 * 6_364_000.0  # about 66.7 m of latitude at 52°N
    legs = math.ceil((north_m - spacing) / spacing) + 1  # outer legs spacing/2 inside the edges
    assert check_manoeuvres(job)["leg_ew"] == legs


async def test_expanding_square_and_sector_search_from_the_centroid(service):
    body = survey_body(region_ned_m=REGION, spacing_m=10.0,
                       patterns=["expanding_square", "sector_search"], n_legs=6)  # fmt: skip
    r = await service.client.post("/v1/predictions?wait=true", json=body)
    job = r.json()
    assert job["status"] == "succeeded", r.text
    datum = np.array(REGION).mean(axis=0)
    wps = fly_patterns([expanding_square(datum, alt_m=20.0, spacing_m=10.0, n_legs=6),
                        sector_search(datum, alt_m=20.0, radius_m=30.0)])  # fmt: skip
    assert job["request"]["mission"]["patterns"] == ["expanding_square", "sector_search"]
    assert job["result"]["summary"]["energy_j"] == simulate(
        MissionSpec(wps), M690A, WindSpec(), ENGINE_FAST).energy_j


@pytest.mark.parametrize(
    ("mission", "field"),
    [
        ({"region_ned_m": [[0, 0], [0, 100], [50, 20], [60, 100], [60, 0]], "spacing_m": 10},
         "body.mission.region_ned_m"),
        ({"region_ned_m": REGION, "spacing_m": 10, "camera": {"sensor_width_mm": 10,
                                                             "focal_length_mm": 10}},
         "body.mission.spacing_m"),
        ({"region_ned_m": REGION}, "body.mission.spacing_m"),
        ({"region_ned_m": REGION[:3], "spacing_m": 10}, "body.mission.region_ned_m"),
        ({"region": [{"lat_deg": 1, "lon_deg": 1}] * 4, "spacing_m": 10}, "body.mission.home"),
        ({"spacing_m": 10}, "body.mission.region_ned_m"),
        ({"region_ned_m": REGION, "spacing_m": 10, "patterns": ["sector_search"],
          "datum_ned_m": [500, 0]}, "body.mission.datum_ned_m"),
        ({"region_ned_m": REGION, "spacing_m": 10, "patterns": ["sector_search"],
          "n_sectors": 4}, "body.mission.n_sectors"),
        ({"region_ned_m": REGION, "spacing_m": 10, "patterns": ["zigzag"]},
         "body.mission.patterns[0]"),
        ({"region_ned_m": REGION, "spacing_m": 10, "edge_inset_m": 90},
         "body.mission.edge_inset_m"),
    ],
)  # fmt: skip
async def test_invalid_survey_is_422_naming_the_field(service, mission, field):
    r = await service.client.post("/v1/predictions", json=survey_body(**mission))
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == PROBLEM
    assert r.json()["errors"][0]["field"] == field, r.json()


SPLINE_SQUARE = [[0.0, 0.0, -10.0], [30.0, 0.0, -10.0], [30.0, 30.0, -10.0], [0.0, 30.0, -10.0]]


async def test_ned_mission_spline_flags_fly_a_spline_under_arducopter(service):
    params = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation="arducopter"))
    energies = []
    for spline in (None, [False, True, True, False]):
        mission = {"type": "ned", "waypoints_ned_m": SPLINE_SQUARE, "spline": spline}
        body = {"mission": mission, "vehicle": {"params": params.to_dict()}, "options": FAST}
        r = await service.client.post("/v1/predictions?wait=true", json=body)
        assert r.status_code == 200, r.text
        job = r.json()
        assert job["status"] == "succeeded", job["error"]
        assert job["request"]["mission"]["spline"] == spline
        energies.append(job["result"]["summary"]["energy_j"])
    spec = MissionSpec(np.array(SPLINE_SQUARE), spline=np.array([False, True, True, False]))
    want = simulate(spec, params, WindSpec(), ENGINE_FAST).energy_j
    assert energies[1] == want and energies[1] != energies[0]


async def test_ned_mission_spline_of_the_wrong_length_is_422(service):
    mission = {"type": "ned", "waypoints_ned_m": SPLINE_SQUARE, "spline": [True, False]}
    r = await service.client.post("/v1/predictions", json={"mission": mission})
    assert r.status_code == 422, r.text
    assert r.headers["content-type"].startswith(PROBLEM)
    assert [e["field"] for e in r.json()["errors"]] == ["body.mission.spline"]
