"""The project's client against the real app (async, over ASGITransport) and its edge cases."""

from __future__ import annotations

import httpx
import pytest
import pytest_asyncio

from app.client import ApiError, AsyncClient, Client, JobTimeoutError
from app.jobs.schemas import JobStatus
from app.predictions.schemas import PredictionCreate
from app.vehicles.schemas import VehicleCreate
from engine.api import SimOptions, simulate
from engine.presets import M690A
from engine.reference import REFERENCE_MISSIONS

MODULE_LOOP = pytest.mark.asyncio(loop_scope="module")

TRIANGLE = {"mission": {"type": "reference", "name": "short-triangle"}, "options": {"dt_s": 0.01}}


@pytest_asyncio.fixture(loop_scope="module")
async def api(service):
    transport = httpx.ASGITransport(app=service.app)
    async with AsyncClient("http://test", transport=transport) as client:
        yield client


@MODULE_LOOP
async def test_async_client_vehicle_crud(api):
    created = await api.create_vehicle(VehicleCreate(name="light", params={"mass_kg": 4.0}))
    assert created.params["mass_kg"] == 4.0
    updated = await api.update_vehicle(created.id, {"params": {"mass_kg": 4.2}})
    assert updated.params["mass_kg"] == 4.2
    assert (await api.get_vehicle(created.id)).name == "light"
    assert created.id in [v.id for v in (await api.list_vehicles()).items]
    await api.delete_vehicle(created.id)
    with pytest.raises(ApiError) as err:
        await api.get_vehicle(created.id)
    assert err.value.status == 404
    assert err.value.problem["type"].endswith("/vehicle-not-found")


@MODULE_LOOP
async def test_async_client_predict_wait_for_job_and_series(api):
    job = await api.predict(PredictionCreate.model_validate(TRIANGLE), wait=False)
    done = await api.wait_for_job(job.id, timeout_s=60)
    assert done.status is JobStatus.succeeded
    ref = REFERENCE_MISSIONS["short-triangle"]
    expected = simulate(ref.mission, M690A, ref.wind, SimOptions(dt_s=0.01))
    assert done.result is not None
    assert done.result.summary.energy_j == expected.energy_j
    series = await api.series(job.id, every=10)
    assert len(series.rows) == len(range(0, expected.series.shape[0], 10))
    assert series.rows[-1][0] == expected.series[::10][-1, 0]
    text = await api.series_csv(job.id)
    assert text.count("\n") == expected.series.shape[0] + 1
    waited = await api.predict(TRIANGLE, wait=30)
    assert waited.status is JobStatus.succeeded
    page = await api.list_jobs(status=JobStatus.succeeded, limit=1)
    assert page.total >= 2 and len(page.items) == 1
    assert (await api.health())["status"] == "ok"
    assert (await api.ready())["status"] == "ready"
    assert [m["name"] for m in await api.reference_missions()] == list(REFERENCE_MISSIONS)


@MODULE_LOOP
async def test_async_client_predict_file_uploads_the_file(api):
    data = b'{"waypoints_ned_m": [[0, 0, -10], [20, 0, -10]], "cruise_speed_m_s": 4}'
    job = await api.predict_file("line.json", data, request={"options": {"dt_s": 0.01}},
                                 wait=30)  # fmt: skip
    assert job.status is JobStatus.succeeded
    assert job.request["mission"]["name"] == "line"
    assert job.request["mission"]["cruise_speed_m_s"] == 4.0
    with pytest.raises(ApiError) as err:
        await api.predict_file("line.json", data, request={"initial_soc_pct": 0})
    assert err.value.problem["errors"][0]["field"] == "request.initial_soc_pct"


@MODULE_LOOP
async def test_async_client_raises_problem_on_invalid_input(api):
    bad = {"mission": {"type": "ned", "waypoints_ned_m": [[0, 0, 3]]}}
    with pytest.raises(ApiError) as err:
        await api.predict(bad)
    assert err.value.status == 422
    assert err.value.problem["errors"][0]["field"] == "body.mission.waypoints_ned_m[0][2]"


@MODULE_LOOP
async def test_async_client_cancel(api):
    # 64 long surveys (over 10 s of work even on a fast machine): neither can end before its
    # cancel, whether a worker has claimed it (running) or not (queued).
    long = {"mission": {"type": "reference", "name": "long-survey"}, "monte_carlo": {"runs": 64}}
    jobs = [await api.predict(long) for _ in range(2)]
    cancelled = [await api.cancel_job(j.id) for j in jobs]
    assert [c.status for c in cancelled] == [JobStatus.cancelled] * 2


def test_sync_client_wait_for_job_times_out_and_parses_errors():
    calls = []

    def handler(request: httpx.Request) -> httpx.Response:
        calls.append(request.url.path)
        if request.url.path.endswith("/missing"):
            return httpx.Response(404, json={"title": "Job not found", "status": 404})
        job: dict[str, object] = {
               "id": "j", "kind": "prediction", "status": "running", "label": None,
               "vehicle_id": None, "progress_pct": 50.0, "attempts": 1,
               "created_at": "2025-01-01T00:00:00Z", "started_at": None, "finished_at": None,
               "run_time_s": None, "expected_steps": 10, "request": {}, "error": None,
               "result": None, "url": "/v1/jobs/j"}  # fmt: skip
        return httpx.Response(200, json=job)

    with Client("http://test", transport=httpx.MockTransport(handler)) as api:
        with pytest.raises(JobTimeoutError):
            api.wait_for_job("j", timeout_s=0.2, poll_s=0.05)
        assert len(calls) >= 3
        with pytest.raises(ApiError, match="404: Job not found"):
            api.get_job("missing")
