"""Dispatcher behaviour with real worker processes: crashes, time limits, restarts."""

from __future__ import annotations

import asyncio
import os
import signal
import time

from app import shm
from tests.conftest import running

LONG = {"mission": {"type": "reference", "name": "long-survey"}, "options": {"dt_s": 0.001}}
SHORT = {"mission": {"type": "reference", "name": "short-triangle"}, "options": {"dt_s": 0.01}}
#: About 11 M steps (dt = 0.1 ms): several seconds, far over the 2 s limit SHORT stays under.
LONGER = {"mission": {"type": "reference", "name": "long-survey"},
          "options": {"dt_s": 0.0001, "output_rate_hz": 1.0}}  # fmt: skip


async def _until(client, job_id, states, timeout_s=90.0, attempts=None):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = (await client.get(f"/v1/jobs/{job_id}")).json()
        if job["status"] in states and attempts in (None, job["attempts"]):
            return job
        await asyncio.sleep(0.02)
    raise AssertionError(f"job never reached {states}: {job}")


async def _kill_worker_during(svc, job_id, attempt=1):
    job = await _until(svc.client, job_id, {"running"}, attempts=attempt)
    pids = svc.app.state.dispatcher.executor.worker_pids()
    assert len(pids) == 1
    os.kill(pids[0], signal.SIGKILL)
    return job


async def test_worker_killed_during_job_retries_then_fails(settings_factory):
    async with running(settings_factory(max_attempts=2)) as svc:
        job = (await svc.client.post("/v1/predictions", json=LONG)).json()
        await _kill_worker_during(svc, job["id"])
        # The pool is recreated and the job runs again: its second attempt succeeds.
        retried = await _until(svc.client, job["id"], {"running", "succeeded"}, attempts=2)
        assert retried["attempts"] == 2
        done = await _until(svc.client, job["id"], {"succeeded", "failed"})
        assert done["status"] == "succeeded", done
        assert done["result"]["summary"]["outcome"] == "completed"

        job = (await svc.client.post("/v1/predictions", json=LONG)).json()
        await _kill_worker_during(svc, job["id"])
        await _kill_worker_during(svc, job["id"], attempt=2)
        failed = await _until(svc.client, job["id"], {"succeeded", "failed"})
        assert failed["status"] == "failed"
        assert failed["attempts"] == 2
        assert failed["error"]["type"].endswith("/worker-died")
        assert failed["error"]["status"] == 500
        # The pool works again afterwards.
        r = await svc.client.post("/v1/predictions?wait=true", json=SHORT)
        assert r.json()["status"] == "succeeded"
        metrics = (await svc.client.get("/metrics")).text
        assert 'mission_energy_dispatcher_events_total{event="worker_died"} 3' in metrics
        # The blocks of the runs whose worker died were released with them.
        assert shm.segments(os.getpid()) == []


async def test_job_over_time_limit_is_stopped_and_fails_and_worker_goes_on(settings_factory):
    async with running(settings_factory(job_time_limit_s=2.0)) as svc:
        executor = svc.app.state.dispatcher.executor
        generation = executor.generation
        job = (await svc.client.post("/v1/predictions", json=LONGER)).json()
        queued = (await svc.client.post("/v1/predictions", json=SHORT)).json()
        failed = await _until(svc.client, job["id"], {"succeeded", "failed"})
        assert failed["status"] == "failed"
        assert failed["error"]["type"].endswith("/time-limit")
        assert failed["attempts"] == 1
        done = await _until(svc.client, queued["id"], {"succeeded", "failed"})
        assert done["status"] == "succeeded"
        assert done["attempts"] == 1
        # The kernel stopped on the cancel flag: no worker was killed.
        assert executor.generation == generation


async def test_queue_full_answers_429(settings_factory):
    async with running(settings_factory(max_queued_jobs=2), ready=False) as svc:
        # Submitted while the worker is still starting (spawn + numba import: > 1 s): they stay
        # queued, and the third finds the queue full.
        codes = []
        for _ in range(3):
            r = await svc.client.post("/v1/predictions", json=SHORT)
            codes.append(r.status_code)
        assert codes == [202, 202, 429]
        assert r.headers["retry-after"] == "5"
        assert r.json()["type"].endswith("/queue-full")
        assert r.headers["content-type"] == "application/problem+json"


async def test_restart_requeues_running_jobs_and_all_finish(settings_factory):
    settings = settings_factory()
    async with running(settings) as svc:
        ids = [(await svc.client.post("/v1/predictions", json=LONG)).json()["id"]
               for _ in range(3)]  # fmt: skip
        await _until(svc.client, ids[0], {"running"})
    assert shm.segments(os.getpid()) == []  # released at shutdown, the job still running
    # The lifespan ended with a job running and two queued: a new server finishes them all.
    async with running(settings) as svc:
        jobs = [await _until(svc.client, i, {"succeeded", "failed"}, 120.0) for i in ids]
        assert [j["status"] for j in jobs] == ["succeeded"] * 3
        assert jobs[0]["attempts"] == 2
        assert [j["attempts"] for j in jobs[1:]] == [1, 1]
        energies = {j["result"]["summary"]["energy_j"] for j in jobs}
        assert len(energies) == 1


async def test_wait_event_keeps_a_cancel_that_comes_with_the_event():
    """Python 3.11's ``asyncio.wait_for`` loses a cancel made in the loop iteration in which
    the event is set (CPython #86296); ``wait_event`` must not (it raises CancelledError)."""
    from app.dispatcher import wait_event

    async def waits_then_runs_on(event: asyncio.Event) -> None:
        await wait_event(event, 30.0)
        await asyncio.sleep(3600)  # a loop going on after a lost cancel

    event = asyncio.Event()
    task = asyncio.create_task(waits_then_runs_on(event))
    await asyncio.sleep(0.01)
    event.set()
    task.cancel()  # the same iteration
    try:
        async with asyncio.timeout(5):
            await task
    except asyncio.CancelledError:
        pass
    else:
        raise AssertionError("the cancel was lost")
    assert await wait_event(asyncio.Event(), 0.01) is False

