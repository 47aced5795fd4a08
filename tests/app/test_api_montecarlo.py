"""Monte-Carlo predictions through the real app and real worker processes."""

from __future__ import annotations

import asyncio
import csv
import io
import itertools
import math
import time

import numpy as np
import pytest
import pytest_asyncio

from app.montecarlo.models import McChunk
from engine.api import SimOptions, simulate
from engine.mcstats import summarize
from engine.montecarlo import Disturbances, MonteCarloSpec, Normal, run_monte_carlo
from engine.presets import M690A
from engine.reference import LONG_SURVEY, SHORT_TRIANGLE
from engine.scenarios import SCENARIOS
from tests.conftest import make_settings, running

pytestmark = pytest.mark.asyncio(loop_scope="module")

FAST = {"dt_s": 0.01}
DISTURBED = {
    "mass_kg": {"std": 0.2},
    "wind_speed_m_s": {"mean": 0.5, "std": 1.0},
    "wind_from_deg": {"std": 15.0},
    "yaw_deg": {"std": 5.0},
    "battery_capacity_ah": {"mean": -1.0, "std": 0.5},
}
#: The same disturbances in engine units.
ENGINE = Disturbances(
    mass_kg=Normal(std=0.2),
    wind_speed_m_s=Normal(0.5, 1.0),
    wind_from_azimuth_rad=Normal(std=math.radians(15.0)),
    yaw_rad=Normal(std=math.radians(5.0)),
    battery_capacity_ah=Normal(-1.0, 0.5),
)
TRIANGLE = {"type": "reference", "name": "short-triangle"}


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def mc(module_dir):
    """An app whose Monte-Carlo jobs go in chunks of two runs, at most 50 runs a job."""
    async with running(make_settings(module_dir, mc_chunk_runs=2, max_mc_runs=50)) as svc:
        yield svc


async def wait_done(client, job_id, timeout_s=120.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = (await client.get(f"/v1/jobs/{job_id}")).json()
        if job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        await asyncio.sleep(0.05)
    raise AssertionError(f"job {job_id} did not finish: {job}")


async def _jobs_total(client):
    return (await client.get("/v1/jobs")).json()["total"]


async def test_monte_carlo_job_equals_the_engine_run_and_replays(mc):
    body = {"mission": TRIANGLE, "options": FAST, "label": "mc",
            "monte_carlo": {"runs": 5, "seed": 4, "disturbances": DISTURBED}}  # fmt: skip
    r = await mc.client.post("/v1/predictions", json=body)
    assert r.status_code == 202, r.text
    assert r.json()["kind"] == "monte_carlo"
    job = await wait_done(mc.client, r.json()["id"])
    assert job["status"] == "succeeded", job
    assert job["progress_pct"] == 100.0

    expected = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind,
                               SimOptions(dt_s=0.01), MonteCarloSpec(5, 4, ENGINE))  # fmt: skip
    res = (await mc.client.get(f"/v1/jobs/{job['id']}/monte-carlo")).json()
    assert res["complete"] and res["runs_done"] == 5 and res["chunks"] == 3  # 2 + 2 + 1 runs
    assert res["disturbances"]["wind_from_deg"] == {"mean": 0.0, "std": 15.0}
    assert res["statistics"] == summarize(expected)["statistics"]
    assert res["energy_kde"] == summarize(expected)["energy_kde"]
    assert res["soc_band"] == summarize(expected)["soc_band"]
    assert set(res["statistics"]["energy_j"]) == {"n", "mean", "std", "min", "max", "p5", "p50",
                                                 "p95"}  # fmt: skip
    assert sum(res["energy_histogram"]["counts"]) == 5
    assert res["outcomes"]["completed"] == 5 and res["share_below_reserve"] == 0.0

    runs = (await mc.client.get(res["runs_url"])).json()
    cols = runs["columns"]
    energy = [row[cols.index("energy_j")] for row in runs["rows"]]
    assert energy == expected.result("energy_j").tolist()
    yaw = [row[cols.index("yaw_deg")] for row in runs["rows"]]
    np.testing.assert_allclose(yaw, np.degrees(expected.table.column("yaw_rad")), rtol=1e-12)
    text = (await mc.client.get(res["runs_csv_url"])).text
    table = list(csv.reader(io.StringIO(text)))
    assert table[0] == cols and len(table) == 6
    assert [float(row[cols.index("energy_j")]) for row in table[1:]] == energy

    r = await mc.client.post(f"/v1/jobs/{job['id']}/monte-carlo/runs/3/replay")
    assert r.status_code == 202, r.text
    replay = await wait_done(mc.client, r.json()["id"])
    assert replay["status"] == "succeeded", replay
    assert replay["request"]["replay_of"] == {"job_id": job["id"], "run": 3}
    assert replay["result"]["summary"]["energy_j"] == energy[3]
    r = await mc.client.post(f"/v1/jobs/{job['id']}/monte-carlo/runs/9/replay")
    assert r.status_code == 409 and r.headers["content-type"] == "application/problem+json"


async def test_scenario_request_from_the_list_runs_the_preset(mc):
    scenarios = (await mc.client.get("/v1/monte-carlo/scenarios")).json()
    names = [s["name"] for s in scenarios]
    assert "long-survey-all" in names and "straight-200m-headwind-9" in names
    preset = next(s for s in scenarios if s["name"] == "straight-200m-tailwind-4.5")
    assert preset["disturbances"]["wind_from_deg"]["std"] == pytest.approx(15.0)
    body = {**preset["request"], "options": FAST}
    body["monte_carlo"] = {**body["monte_carlo"], "runs": 3}
    r = await mc.client.post("/v1/predictions?wait=true", json=body)
    assert r.status_code == 200, r.text
    res = (await mc.client.get(f"/v1/jobs/{r.json()['id']}/monte-carlo")).json()
    s = SCENARIOS["straight-200m-tailwind-4.5"]
    expected = run_monte_carlo(s.mission, M690A, s.wind, SimOptions(dt_s=0.01), s.spec(runs=3))
    assert res["scenario"] == s.name
    assert res["statistics"]["energy_j"] == summarize(expected)["statistics"]["energy_j"]


@pytest.mark.parametrize(("monte_carlo", "field"), [
    ({"runs": 51}, "body.monte_carlo.runs"),
    ({"runs": 2, "scenario": "moon"}, "body.monte_carlo.scenario"),
    ({"runs": 2, "scenario": "long-survey-all", "disturbances": {}}, "body.monte_carlo"),
    ({"runs": 2, "disturbances": {"mass_kg": {"std": -1}}},
     "body.monte_carlo.disturbances.mass_kg.std"),
    ({"runs": 20, "disturbances": {"battery_resistance_ohm": {"std": 1.0}}},
     "body.monte_carlo.disturbances.battery_resistance_ohm"),
    ({"runs": 2, "disturbances": {"colour": {"std": 1.0}}},
     "body.monte_carlo.disturbances.colour"),
])  # fmt: skip
async def test_bad_monte_carlo_requests_name_the_field(mc, monte_carlo, field):
    before = await _jobs_total(mc.client)
    body = {"mission": TRIANGLE, "options": FAST, "monte_carlo": monte_carlo}
    r = await mc.client.post("/v1/predictions", json=body)
    assert r.status_code == 422, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert field in [e["field"] for e in r.json()["errors"]]
    assert await _jobs_total(mc.client) == before  # nothing stored


async def test_cancel_stops_the_chunk_on_its_worker(settings_factory):
    """One chunk of 16 long flights at dt = 1 ms (seconds of work): the cancel reaches the
    kernel through shared memory; the worker answers 'cancelled' and nothing is stored."""
    settings = settings_factory(mc_chunk_runs=16, worker_processes=1)
    async with running(settings) as svc:
        body = {"mission": {"type": "reference", "name": "long-survey"},
                "options": {"dt_s": 0.001, "output_rate_hz": 1.0},
                "monte_carlo": {"runs": 16, "disturbances": {"mass_kg": {"std": 0.1}}}}  # fmt: skip
        job_id = (await svc.client.post("/v1/predictions", json=body)).json()["id"]
        deadline = time.monotonic() + 120.0
        while (await svc.client.get(f"/v1/jobs/{job_id}")).json()["status"] != "running":
            assert time.monotonic() < deadline
            await asyncio.sleep(0.02)
        await asyncio.sleep(0.3)  # the chunk is on the worker
        r = await svc.client.post(f"/v1/jobs/{job_id}/cancel")
        assert r.json()["status"] == "cancelled"
        while svc.app.state.dispatcher.inflight:
            assert time.monotonic() < deadline
            await asyncio.sleep(0.02)
        assert svc.app.state.metrics.events["cancelled_on_worker"] == 1
        res = (await svc.client.get(f"/v1/jobs/{job_id}/monte-carlo")).json()
        assert res["status"] == "cancelled" and res["runs_done"] == 0
        with svc.app.state.sessions() as s:
            assert s.query(McChunk).filter_by(job_id=job_id).count() == 0


async def test_cancel_keeps_the_runs_flown_so_far(settings_factory):
    settings = settings_factory(mc_chunk_runs=1, worker_processes=2)
    async with running(settings) as svc:
        body = {"mission": {"type": "reference", "name": "long-survey"}, "options": FAST,
                "monte_carlo": {"runs": 40, "disturbances": {"mass_kg": {"std": 0.1}}}}  # fmt: skip
        job_id = (await svc.client.post("/v1/predictions", json=body)).json()["id"]
        url = f"/v1/jobs/{job_id}/monte-carlo"
        deadline = time.monotonic() + 120.0
        while (await svc.client.get(url)).json()["runs_done"] < 2:
            assert time.monotonic() < deadline
            await asyncio.sleep(0.02)
        job = (await svc.client.get(f"/v1/jobs/{job_id}")).json()
        assert job["status"] == "running" and 0.0 < job["progress_pct"] < 100.0
        r = await svc.client.post(f"/v1/jobs/{job_id}/cancel")
        assert r.json()["status"] == "cancelled"
        while svc.app.state.dispatcher.inflight:  # chunks on workers stop; later ones are dropped
            assert time.monotonic() < deadline
            await asyncio.sleep(0.02)
        res = (await svc.client.get(url)).json()
        assert res["status"] == "cancelled" and not res["complete"]
        assert 2 <= res["runs_done"] < 40
        assert res["statistics"]["energy_j"]["n"] == res["runs_done"]
        assert res["progress_pct"] == pytest.approx(100.0 * res["runs_done"] / 40, abs=0.01)
        await asyncio.sleep(0.3)
        assert (await svc.client.get(url)).json()["runs_done"] == res["runs_done"]
        with svc.app.state.sessions() as s:
            chunks = s.query(McChunk).filter_by(job_id=job_id).all()
        assert len(chunks) == res["runs_done"]  # one run per chunk
        # Each kept run is the engine's run of that index.
        rows = (await svc.client.get(f"{url}/runs")).json()
        cols = rows["columns"]
        spec = MonteCarloSpec(40, disturbances=Disturbances(mass_kg=Normal(std=0.1)))
        k = rows["rows"][-1][0]
        mission = LONG_SURVEY.mission
        table = run_monte_carlo(mission, M690A, LONG_SURVEY.wind, SimOptions(dt_s=0.01), spec,
                                start=k, stop=k + 1)  # fmt: skip
        vehicle, wind, offset = table.table.inputs(0)
        alone = simulate(mission, vehicle, wind, SimOptions(dt_s=0.01), initial_offset=offset)
        assert rows["rows"][-1][cols.index("energy_j")] == alone.energy_j


async def test_openapi_documents_the_monte_carlo_and_batch_endpoints():
    from app.openapi import openapi_document

    paths = openapi_document()["paths"]
    for path in ("/v1/jobs/{job_id}/monte-carlo", "/v1/jobs/{job_id}/monte-carlo/runs",
                 "/v1/jobs/{job_id}/monte-carlo/runs/{run}/replay", "/v1/monte-carlo/scenarios",
                 "/v1/batches", "/v1/batches/{batch_id}", "/v1/batches/{batch_id}/summary",
                 "/v1/batches/{batch_id}/cancel"):  # fmt: skip
        assert path in paths, path
    post = paths["/v1/batches"]["post"]
    assert {"200", "202", "422"} <= set(post["responses"])
    assert any(p["name"] == "idempotency-key" for p in post["parameters"])


async def test_chunks_cover_every_run_once_and_use_the_batch_lanes(settings_factory):
    from app.montecarlo.runner import chunk_size, plan_chunks
    from engine.montecarlo import BATCH_LANES

    settings = settings_factory()
    # Long runs: 5 s each is about one run; with many runs the chunk fills the lanes instead.
    size = chunk_size(runs=1000, steps_per_run=1_200_000, sec_per_step=1e-6,
                      settings=settings, workers=2)  # fmt: skip
    assert size == BATCH_LANES
    short = chunk_size(runs=1000, steps_per_run=7000, sec_per_step=1e-6, settings=settings,
                       workers=2)  # fmt: skip
    assert short % BATCH_LANES == 0 and short <= settings.mc_max_chunk_runs
    # Few runs: about 5 s each chunk (4 runs of 1.2 s) but both workers busy: 3 + 2.
    assert chunk_size(runs=5, steps_per_run=1_200_000, sec_per_step=1e-6, settings=settings,
                      workers=2) == 3  # fmt: skip
    plan = plan_chunks(100, [(16, 32), (64, 70)], 16)
    covered = sorted([*plan, (16, 32), (64, 70)])
    assert covered[0][0] == 0 and covered[-1][1] == 100
    assert all(a[1] == b[0] for a, b in itertools.pairwise(covered))
    assert all(b - a <= 16 for a, b in plan)


async def test_a_chunk_that_reaches_the_runner_after_the_cancel_is_not_stored(settings_factory):
    """Once a job says ``cancelled`` its runs no longer change: a chunk flown just before the
    cancel but handed to the store after it is dropped (``store.store_chunk``)."""
    from app.montecarlo import store

    settings = settings_factory(mc_chunk_runs=1, worker_processes=2)
    async with running(settings) as svc:
        body = {"mission": {"type": "reference", "name": "long-survey"}, "options": FAST,
                "monte_carlo": {"runs": 40}}  # fmt: skip
        job_id = (await svc.client.post("/v1/predictions", json=body)).json()["id"]
        r = await svc.client.post(f"/v1/jobs/{job_id}/cancel")
        assert r.json()["status"] == "cancelled"
        late = {"start": 39, "stop": 40, "columns": [], "runs": b"", "band_points": 0,
                "bands": b"", "run_time_s": 0.1}  # fmt: skip
        assert store.store_chunk(svc.app.state.sessions, job_id, late) is False
        with svc.app.state.sessions() as s:
            assert s.query(McChunk).filter_by(job_id=job_id, start=39).count() == 0
