"""Run a Monte-Carlo job: its runs in chunks over the worker pool, each chunk stored as it ends.

The dispatcher hands a claimed ``monte_carlo`` job to :func:`run_job` (in place of one worker
call). Up to ``executor.capacity`` chunks are on workers at once; each is one
``monte_carlo_chunk`` job, :func:`app.montecarlo.jobs.run_monte_carlo_chunk` (one compiled
``simulate_batch`` per 64 MiB of output). A chunk is stored as soon as it ends, so:

* progress is runs stored / runs (and the job's ``progress_pct`` follows it);
* a cancel stops new chunks and, through their shared-memory blocks, the chunks on workers
  within milliseconds (a stopped chunk is dropped); the chunks stored before it are kept, and
  none after it (:func:`app.montecarlo.store.store_chunk`);
* a crash or restart re-queues the job, which then flies only the ranges not yet stored.

A chunk over ``job_time_limit_s`` raises ``TimeoutError`` and a dead worker
``BrokenProcessPool``: the dispatcher handles both as for a prediction.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from typing import Any, Protocol

from sqlalchemy.orm import Session, sessionmaker

from app.errors import InvalidInputError, problem_dict
from app.executor import JobExecutor, RunHandle
from app.jobs import queue
from app.jobs.queue import ClaimedJob
from app.jobs.registry import JobKind
from app.jobs.schemas import JobStatus
from app.metrics import Metrics
from app.montecarlo import store
from app.settings import Settings
from app.worker import JobCall
from engine import BATCH_LANES, InvalidParameterError

__all__ = ["chunk_size", "plan_chunks", "run_job"]

_log = logging.getLogger(__name__)


class Host(Protocol):
    """What the runner needs from the dispatcher."""

    settings: Settings
    sessions: sessionmaker[Session]
    executor: JobExecutor
    metrics: Metrics
    #: Running estimate of the engine's cost per integration step (s).
    sec_per_step: float


def chunk_size(*, runs: int, steps_per_run: int, sec_per_step: float, settings: Settings,
               workers: int) -> int:  # fmt: skip
    """Runs per chunk: ``mc_chunk_runs``, or about ``mc_chunk_target_s`` of engine time each,
    at most ``mc_max_chunk_runs`` and small enough that every worker gets a chunk.

    When each worker has at least :data:`~engine.montecarlo.BATCH_LANES` runs, the size is a
    multiple of it (``simulate_batch`` flies that many side by side, about three times the
    throughput of one after another), even if a chunk then takes longer than the target.
    """
    if settings.mc_chunk_runs:
        return min(settings.mc_chunk_runs, runs)
    per_run_s = max(steps_per_run * sec_per_step, 1e-6)
    size = max(1, round(settings.mc_chunk_target_s / per_run_s))
    size = min(size, settings.mc_max_chunk_runs, math.ceil(runs / max(workers, 1)))
    lanes = BATCH_LANES
    if runs >= lanes * max(workers, 1) and settings.mc_max_chunk_runs >= lanes:
        size = max(lanes, size - size % lanes)
    return max(1, size)


def plan_chunks(runs: int, stored: list[tuple[int, int]], size: int) -> list[tuple[int, int]]:
    """Ranges of at most ``size`` runs covering ``0..runs`` except the ``stored`` ranges."""
    todo, at = [], 0
    for start, stop in [*sorted(stored), (runs, runs)]:
        for lo in range(at, start, size):
            todo.append((lo, min(lo + size, start)))
        at = max(at, stop)
    return todo


def _problem(host: Host, out: dict[str, Any]) -> dict[str, Any]:
    err = out["error"]
    base = host.settings.problem_base_uri
    if err["kind"] == "invalid_parameter":
        exc = InvalidInputError.from_engine(InvalidParameterError(err["field"], err["reason"]),
                                            ["body"])  # fmt: skip
        return problem_dict(base, status=422, slug=exc.slug, title=exc.title, detail=exc.detail,
                            instance=None, errors=[e.model_dump() for e in exc.errors])  # fmt: skip
    return problem_dict(base, status=500, slug="engine-error", title="Engine error",
                        detail=err["reason"], instance=None)  # fmt: skip


async def run_job(host: Host, job: ClaimedJob) -> None:
    """Fly every run of ``job`` not yet stored, then mark it succeeded (unless cancelled)."""
    runs = int(job.payload["monte_carlo"]["runs"])
    stored = await asyncio.to_thread(store.stored_ranges, host.sessions, job.id)
    size = chunk_size(runs=runs, steps_per_run=max(job.expected_steps // runs, 1),
                      sec_per_step=host.sec_per_step, settings=host.settings,
                      workers=host.executor.capacity)  # fmt: skip
    todo = plan_chunks(runs, stored, size)
    done = sum(b - a for a, b in stored)
    pending: dict[asyncio.Future[dict[str, Any]], tuple[RunHandle, float]] = {}
    limit_s = host.settings.job_time_limit_s
    cancelled = False
    while todo or pending:
        if not cancelled:
            status = await asyncio.to_thread(store.job_status, host.sessions, job.id)
            cancelled = status != JobStatus.running
            if cancelled:  # stop the chunks on the workers now; the stored ones are kept
                for handle, _t0 in pending.values():
                    handle.cancel()
        while todo and not cancelled and len(pending) < host.executor.capacity:
            start, stop = todo.pop(0)
            chunk_payload = {**job.payload, "chunk": {"start": start, "stop": stop, "threads": 1}}
            handle = host.executor.submit(JobCall(JobKind.MONTE_CARLO_CHUNK), chunk_payload,
                                          runs=stop - start)  # fmt: skip
            pending[handle.future] = (handle, time.monotonic())
        if not pending:
            break
        finished, _ = await asyncio.wait(pending, timeout=host.settings.dispatch_poll_s,
                                         return_when=asyncio.FIRST_COMPLETED)  # fmt: skip
        for fut in finished:
            pending.pop(fut)
            out = fut.result()  # BrokenProcessPool goes to the dispatcher
            if out.get("cancelled"):  # stopped on its worker: nothing of it is kept
                host.metrics.events["cancelled_on_worker"] += 1
                continue
            if "error" in out:
                await asyncio.to_thread(queue.fail, host.sessions, job.id, _problem(host, out))
                host.metrics.events["failed"] += 1
                return
            n = out["stop"] - out["start"]
            if await asyncio.to_thread(store.store_chunk, host.sessions, job.id, out):
                done += n
            if out["run_time_s"] > 0.5:  # the dispatcher's cost estimate, as a prediction does
                rate = out["run_time_s"] / (n * max(job.expected_steps // runs, 1))
                host.sec_per_step = 0.7 * host.sec_per_step + 0.3 * rate
            await asyncio.to_thread(store.update_progress, host.sessions, job.id, done / runs)
        if any(time.monotonic() - t0 > limit_s for _handle, t0 in pending.values()):
            raise TimeoutError(f"a chunk of job {job.id} ran over {limit_s:g} s")
    if cancelled:
        _log.info("Monte-Carlo job %s cancelled with %d of %d runs kept", job.id, done, runs)
        return
    if await asyncio.to_thread(store.finish, host.sessions, job.id):
        host.metrics.events["succeeded"] += 1
