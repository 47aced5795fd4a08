"""The firmware navigation models through the real app and a real worker (issue #17)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from engine.api import SimOptions, simulate
from engine.mission import MissionSpec
from engine.presets import M690A
from tests.app.test_api_predictions import PROBLEM, SQUARE, wait_done

pytestmark = pytest.mark.asyncio(loop_scope="module")


@pytest.mark.parametrize("nav", ["arducopter", "arducopter_legacy", "px4"])
async def test_prediction_flies_the_firmware_model_and_reports_waypoint_timing(service, nav):
    body = {
        "mission": {"type": "ned", "waypoints_ned_m": SQUARE, "cruise_speed_m_s": 4.0},
        "vehicle": {"params": {"autopilot": {"navigation": nav}}},
        "options": {"dt_s": 0.01, "output_rate_hz": 5.0},
    }
    r = await service.client.post("/v1/predictions", json=body)
    assert r.status_code == 202, r.text
    done = await wait_done(service.client, r.json()["id"])
    assert done["status"] == "succeeded", done
    vehicle = M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=nav))
    expected = simulate(MissionSpec(np.array(SQUARE), cruise_speed_m_s=4.0), vehicle,
                        options=SimOptions(dt_s=0.01, output_rate_hz=5.0))  # fmt: skip
    summary = done["result"]["summary"]
    assert summary["flight_time_s"] == expected.flight_time_s
    assert summary["energy_j"] == expected.energy_j
    assert summary["distance_flown_m"] == pytest.approx(expected.summary()["distance_flown_m"])
    assert [w["index"] for w in summary["waypoints"]] == [0, 1, 2]
    assert summary["waypoints"] == list(expected.summary()["waypoints"])


async def test_unknown_navigation_model_is_a_problem_naming_the_field(service):
    r = await service.client.post("/v1/vehicles", json={
        "name": "bad", "params": {"autopilot": {"navigation": "px5"}}})  # fmt: skip
    assert r.status_code == 422
    assert r.headers["content-type"] == PROBLEM
    assert [e["field"] for e in r.json()["errors"]] == ["body.params.autopilot.navigation"]


async def test_bad_track_scaler_gain_is_a_problem_naming_the_field(service):
    r = await service.client.post("/v1/vehicles", json={
        "name": "bad", "params": {"autopilot": {"navigation": "arducopter",
                                                "pos_xy_p": -1.0}}})  # fmt: skip
    assert r.status_code == 422
    assert r.headers["content-type"] == PROBLEM
    assert [e["field"] for e in r.json()["errors"]] == ["body.params.autopilot.pos_xy_p"]
