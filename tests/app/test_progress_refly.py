"""Progress of a run flown twice (``engine.api.simulate``: a flight past its first turbulence
horizon is flown again from the start): the API's simulated time never goes back. A real
worker, shared memory and the kernel."""

from __future__ import annotations

import asyncio
import sqlite3
import time

import pytest

from engine.api import FIRST_HORIZON_FACTOR, FIRST_HORIZON_MARGIN_S
from tests.conftest import running

#: 60 m north at 3 m/s into a 15 m/s wind from the north: the vehicle never arrives and flies
#: to its time limit (218 s), past its first horizon (121.5 s for the 49.2 s nominal flight),
#: so it is flown twice; dt = 0.1 ms makes that 1.2 M + 2.2 M steps, seconds to watch.
HEADWIND = {
    "mission": {"type": "ned", "waypoints_ned_m": [[0.0, 0.0, -10.0], [60.0, 0.0, -10.0]],
                "cruise_speed_m_s": 3.0},
    "wind": {"speed_m_s": 15.0, "from_deg": 0.0, "turbulence": True},
    "options": {"dt_s": 0.0001, "output_rate_hz": 1.0},
}  # fmt: skip


async def test_a_run_flown_again_reports_no_time_going_back(settings_factory):
    async with running(settings_factory()) as svc:
        r = await svc.client.post("/v1/predictions", json=HEADWIND)
        assert r.status_code == 202, r.text
        job = r.json()
        seen: list[float] = []
        deadline = time.monotonic() + 180.0
        while True:
            assert time.monotonic() < deadline, seen
            now = (await svc.client.get(f"/v1/jobs/{job['id']}")).json()
            if now["status"] not in ("queued", "running"):
                break
            if now["simulated_time_s"] is not None:
                seen.append(now["simulated_time_s"])
            await asyncio.sleep(0.02)
        assert now["status"] == "succeeded", now
        result = now["result"]["summary"]
        assert result["outcome"] == "time_limit"
        nominal_s = now["expected_steps"] * 1e-4
        horizon_s = nominal_s * FIRST_HORIZON_FACTOR + FIRST_HORIZON_MARGIN_S
        assert result["flight_time_s"] > horizon_s  # so it was flown twice
        # Watched during both flights: readings up to the first horizon and past it.
        assert len(seen) > 10 and seen[-1] > horizon_s and min(seen) < horizon_s, seen
        assert seen == sorted(seen), seen


async def test_progress_does_not_go_back_while_the_result_is_stored(settings_factory):
    """Once a run is over, its clock (the shared-memory block, ``app.shm``) is released at once,
    while its result is still being written: the job stays ``running`` and the API reads no
    simulated time. It used to fall back to the estimate from the elapsed time, lower than the
    progress already shown (the web page saw 99 % then 82.3 %). The store is held here by a
    real writer holding SQLite's write lock (a busy database), within its 5 s busy timeout."""
    settings = settings_factory()
    if not settings.sqlalchemy_url.startswith("sqlite:"):
        pytest.skip("holds SQLite's write lock")
    async with running(settings) as svc:
        dispatcher = svc.app.state.dispatcher
        r = await svc.client.post("/v1/predictions", json=HEADWIND)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        seen: list[tuple[float, float]] = []  # (simulated time, progress) while it flies
        deadline = time.monotonic() + 180.0
        while not seen or seen[-1][0] < 5.0:  # a few readings into the flight
            assert time.monotonic() < deadline, seen
            now = (await svc.client.get(f"/v1/jobs/{job_id}")).json()
            assert now["status"] in ("queued", "running"), now
            if now["simulated_time_s"]:
                seen.append((now["simulated_time_s"], now["progress_pct"]))
            await asyncio.sleep(0.02)
        lock = sqlite3.connect(settings.data_dir / "mission-energy.db", timeout=5.0)
        try:
            lock.execute("BEGIN IMMEDIATE")  # the write lock: the result's store waits
            handle = dispatcher._handles[job_id]  # the run on its worker (internal: the window)
            while not handle.future.done():
                assert time.monotonic() < deadline
                now = (await svc.client.get(f"/v1/jobs/{job_id}")).json()
                seen.append((now["simulated_time_s"], now["progress_pct"]))
                await asyncio.sleep(0.02)
            assert handle.times_s() is None  # the clock is released; the store is waiting
            await asyncio.sleep(0.3)
            held = (await svc.client.get(f"/v1/jobs/{job_id}")).json()
        finally:
            lock.rollback()
            lock.close()
        assert held["status"] == "running", held
        assert held["simulated_time_s"] == max(t for t, _ in seen), (held, seen[-3:])
        assert held["progress_pct"] >= max(p for _, p in seen), (held, seen[-3:])
        while now["status"] in ("queued", "running"):
            assert time.monotonic() < deadline
            await asyncio.sleep(0.05)
            now = (await svc.client.get(f"/v1/jobs/{job_id}")).json()
        assert now["status"] == "succeeded", now
