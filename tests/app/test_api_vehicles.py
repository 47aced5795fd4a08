"""Vehicle profile endpoints through the real app."""

from __future__ import annotations

import pytest

from engine.presets import M690A

pytestmark = pytest.mark.asyncio(loop_scope="module")

PROBLEM = "application/problem+json"


async def test_list_vehicles_includes_the_read_only_preset(service):
    r = await service.client.get("/v1/vehicles")
    assert r.status_code == 200
    items = r.json()["items"]
    assert items[0]["id"] == "m690a"
    assert items[0]["read_only"] is True
    assert items[0]["params"]["mass_kg"] == M690A.mass_kg
    assert items[0]["params"]["battery_capacity_ah"] == M690A.battery_capacity_ah


async def test_create_get_update_delete_vehicle_round_trip(service):
    c = service.client
    r = await c.post("/v1/vehicles", json={"name": "heavy", "params": {"mass_kg": 5.5}})
    assert r.status_code == 201, r.text
    vid = r.json()["id"]
    assert r.headers["location"] == f"/v1/vehicles/{vid}"
    assert r.json()["params"]["mass_kg"] == 5.5
    assert r.json()["params"]["battery_e0_v"] == M690A.battery_e0_v
    r = await c.patch(
        f"/v1/vehicles/{vid}",
        json={"params": {"autopilot": {"max_climb_m_s": 3.0}}, "description": "x"},
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["params"]["autopilot"]["max_climb_m_s"] == 3.0
    assert body["params"]["mass_kg"] == 5.5
    assert body["description"] == "x"
    assert (await c.get(f"/v1/vehicles/{vid}")).json()["params"] == body["params"]
    ids = [v["id"] for v in (await c.get("/v1/vehicles")).json()["items"]]
    assert vid in ids
    assert (await c.delete(f"/v1/vehicles/{vid}")).status_code == 204
    r = await c.get(f"/v1/vehicles/{vid}")
    assert r.status_code == 404
    assert r.headers["content-type"] == PROBLEM
    assert r.json()["type"].endswith("/vehicle-not-found")


@pytest.mark.parametrize(
    ("params", "field"),
    [
        ({"mass_kg": -1.0}, "body.params.mass_kg"),
        ({"mass_kg": "heavy"}, "body.params.mass_kg"),
        ({"mass_kg": 60.0}, "body.params.mass_kg"),  # cannot hover: engine consistency check
        ({"wings": 2}, "body.params.wings"),
        ({"autopilot": {"max_climb_m_s": 0.0}}, "body.params.autopilot.max_climb_m_s"),
        ({"efficiency_coefficients": [1.0, 2.0]}, "body.params.efficiency_coefficients"),
    ],
)
async def test_create_vehicle_invalid_param_names_its_field(service, params, field):
    r = await service.client.post("/v1/vehicles", json={"name": "bad", "params": params})
    assert r.status_code == 422
    assert r.headers["content-type"] == PROBLEM
    problem = r.json()
    assert problem["status"] == 422
    assert problem["instance"] == "/v1/vehicles"
    assert [e["field"] for e in problem["errors"]] == [field]


async def test_create_vehicle_schema_error_has_field_path(service):
    r = await service.client.post("/v1/vehicles", json={"name": "", "colour": "red"})
    assert r.status_code == 422
    fields = sorted(e["field"] for e in r.json()["errors"])
    assert fields == ["body.colour", "body.name"]


@pytest.mark.parametrize("method", ["patch", "delete"])
async def test_preset_cannot_be_changed(service, method):
    kwargs = {"json": {"name": "mine"}} if method == "patch" else {}
    r = await getattr(service.client, method)("/v1/vehicles/M690A", **kwargs)
    assert r.status_code == 409
    assert r.json()["type"].endswith("/vehicle-read-only")
    assert (await service.client.get("/v1/vehicles/m690a")).json()["name"] == "M690A"


async def test_unknown_route_is_problem_json(service):
    r = await service.client.get("/v1/nothing")
    assert r.status_code == 404
    assert r.headers["content-type"] == PROBLEM
    assert r.json() == {
        "type": "https://mission-energy.dev/problems/not-found",
        "title": "Not Found",
        "status": 404,
        "instance": "/v1/nothing",
    }
