"""The dispatcher: an asyncio task of the lifespan that feeds queued jobs to the executor.

A job is claimed from the database (``running``), run on a worker, and its result stored in
one transaction. A worker that dies breaks the pool: the pool is recreated and the job is
re-queued until it has had ``max_attempts`` runs, then failed.

Running jobs report their simulated time through the executor's :class:`RunHandle`
(:meth:`Dispatcher.simulated_s`, the API's progress) and stop when asked
(:meth:`Dispatcher.cancel`): the kernel ends with the outcome ``cancelled``, nothing is stored,
and the worker takes the next job. A job over the time limit is stopped the same way and
failed; only when its worker does not stop within ``cancel_grace_s`` is the pool restarted (the
other jobs it killed are re-queued without counting the attempt).

Several servers on one database (:mod:`app.jobs.queue`): each dispatcher claims under its own
name (:attr:`Dispatcher.owner`), renews the lease of its running jobs every third of
``job_lease_s``, stops those cancelled through another server, and re-queues the jobs of
servers whose lease ran out. A graceful stop hands its running jobs back to the queue.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from sqlalchemy.orm import Session, sessionmaker

from app.calibration import service as calibration_service
from app.errors import InvalidInputError, problem_dict
from app.executor import JobExecutor, RunHandle
from app.jobs import queue
from app.jobs.registry import JobKind, UnknownJobKindError, resolve
from app.metrics import Metrics
from app.montecarlo import runner as montecarlo_runner
from app.settings import Settings
from app.worker import JobCall
from engine import InvalidParameterError

__all__ = ["SUCCESS_HOOKS", "Dispatcher"]

_log = logging.getLogger(__name__)

#: What a job kind stores beside its result when it succeeds, in the same transaction:
#: (session, job id, summary) -> the summary to keep (``app.jobs.queue.succeed``).
SUCCESS_HOOKS: dict[str, Callable[[Session, str, dict[str, Any]], dict[str, Any]]] = {
    JobKind.VEHICLE_CALIBRATION: calibration_service.store_calibrated_vehicle,
}


async def wait_event(event: asyncio.Event, timeout_s: float) -> bool:
    """Wait until ``event`` is set (True) or ``timeout_s`` passes (False).

    ``asyncio.timeout``, not ``asyncio.wait_for``: on Python 3.11 ``wait_for`` returns normally
    when its task is cancelled in the loop iteration in which the event is set, so the cancel is
    lost (CPython issue #86296, bpo-42130; wait_for was rebuilt on ``timeout`` in 3.12). The
    dispatcher's loop then ran on after :meth:`Dispatcher.stop` cancelled it, and ``stop`` waited
    for it forever (a CI run hung at a server's shutdown just after a job ended, 2026-12-18).
    """
    try:
        async with asyncio.timeout(timeout_s):
            await event.wait()
    except TimeoutError:
        return False
    return True


class Dispatcher:
    """Moves jobs from the database queue to the executor and results back.

    Parameters
    ----------
    settings : Settings
        Time limit, attempts, poll interval.
    sessions : sessionmaker
        Database sessions.
    executor : JobExecutor
        Where jobs run.
    metrics : Metrics
        Counters to update.
    """

    def __init__(self, *, settings: Settings, sessions: sessionmaker[Session],
                 executor: JobExecutor, metrics: Metrics) -> None:  # fmt: skip
        self.settings = settings
        self.sessions = sessions
        self.executor = executor
        self.metrics = metrics
        #: Running estimate of the engine's cost per integration step (s), for progress.
        self.sec_per_step = 1.5e-6
        self._inflight: dict[str, asyncio.Task[None]] = {}
        self._handles: dict[str, RunHandle] = {}
        #: The furthest simulated time each running job reported (:meth:`simulated_s`).
        self._furthest: dict[str, float] = {}
        self._furthest_lock = threading.Lock()
        self._cancel_asked: set[str] = set()
        self._done: dict[str, asyncio.Event] = {}
        self._deliberate: set[int] = set()
        self._wake = asyncio.Event()
        self._task: asyncio.Task[None] | None = None
        #: This server's name on the jobs it claims.
        self.owner = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(3)}"
        self._leased_at = 0.0

    @property
    def running(self) -> bool:
        """The dispatch loop is alive."""
        return self._task is not None and not self._task.done()

    @property
    def inflight(self) -> int:
        """Jobs on workers now."""
        return len(self._inflight)

    async def start(self) -> None:
        """Re-queue jobs left running by a previous server, then start the loop."""
        n = await asyncio.to_thread(queue.requeue_running, self.sessions)
        if n:
            _log.warning("re-queued %d job(s) left running", n)
            self.metrics.events["requeued_at_start"] += n
        self._task = asyncio.create_task(self._loop(), name="dispatcher")

    async def stop(self) -> None:
        """Stop dispatching; the jobs on workers go back to the queue (their attempt counted)
        for this server's next start or another server."""
        running = list(self._inflight)
        tasks = [t for t in (self._task, *self._inflight.values()) if t is not None]
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        for job_id in running:
            with contextlib.suppress(Exception):  # left running: re-queued when its lease ends
                await asyncio.to_thread(queue.requeue, self.sessions, job_id, count_attempt=True,
                                        owner=self.owner)  # fmt: skip

    def wake(self) -> None:
        """Look at the queue now (a job was submitted)."""
        self._wake.set()

    async def wait(self, job_id: str, timeout_s: float) -> bool:
        """Wait until ``job_id`` ends (or ``timeout_s``); returns whether it ended."""
        event = self._done.setdefault(job_id, asyncio.Event())
        try:
            return await wait_event(event, timeout_s)
        finally:
            if job_id not in self._inflight:
                self._done.pop(job_id, None)

    def simulated_s(self, job_id: str) -> float | None:
        """Simulated time (s) a running job has reached (the mean over a batch's runs); None
        when it is not on a worker or its executor cannot tell. Safe from any thread.

        Never less than it said before: a run that outlives its first turbulence horizon is
        flown again from the start (``engine.api.simulate``), and its clock with it; and once
        the run is over and its clock released (``app.shm``: the block is freed when the
        worker's future resolves), while its result is still being stored, the furthest time
        it reported rather than None (the API's progress would fall back to an estimate from
        the elapsed time, which may be lower: a progress bar going back, seen from the web
        page, 99 % then 82.3 %)."""
        handle = self._handles.get(job_id)
        times = handle.times_s() if handle is not None else None
        with self._furthest_lock:
            before = self._furthest.get(job_id)
            if not times:
                return before
            t = max(sum(times) / len(times), before or 0.0)
            if job_id in self._handles:
                self._furthest[job_id] = t
        return t

    def cancel(self, job_id: str) -> bool:
        """Stop ``job_id`` on its worker (call after marking it cancelled in the database).

        Returns whether a running kernel was asked to stop.
        """
        if job_id not in self._inflight:
            return False
        handle = self._handles.get(job_id)
        if handle is None:  # claimed, not yet submitted: _run cancels it once it is
            self._cancel_asked.add(job_id)
            return True
        return handle.cancel()

    def ended(self, job_id: str) -> None:
        """Wake whoever waits on ``job_id`` (it ended, e.g. was cancelled)."""
        event = self._done.get(job_id)
        if event is not None:
            event.set()

    async def _lease(self) -> None:
        """Renew this server's leases; stop its jobs ended elsewhere; re-queue dead servers'."""
        now = time.monotonic()
        if now - self._leased_at < self.settings.job_lease_s / 3:
            return
        self._leased_at = now
        lease_s = self.settings.job_lease_s
        ended = await asyncio.to_thread(queue.renew, self.sessions, self.owner,
                                        list(self._inflight), lease_s)  # fmt: skip
        for job_id in ended:  # e.g. cancelled through another server: stop its kernel
            if job_id in self._inflight and self.cancel(job_id):
                _log.info("job %s ended elsewhere; stopping its run", job_id)
        if queue.shared_database(self.sessions):
            n = await asyncio.to_thread(queue.requeue_expired, self.sessions)
            if n:
                _log.warning("re-queued %d job(s) of a server that stopped renewing them", n)
                self.metrics.events["requeued_expired"] += n

    async def _loop(self) -> None:
        while True:
            try:
                await self._lease()
                await self._fill()
            except Exception:
                _log.exception("dispatcher iteration failed")
            await wait_event(self._wake, self.settings.dispatch_poll_s)
            self._wake.clear()

    async def _fill(self) -> None:
        if not self.executor.ready:
            return
        while len(self._inflight) < self.executor.capacity:
            job = await asyncio.to_thread(queue.claim_next, self.sessions,
                                          sec_per_step=self.sec_per_step, owner=self.owner,
                                          lease_s=self.settings.job_lease_s)  # fmt: skip
            if job is None:
                return
            task = asyncio.create_task(self._run(job), name=f"job-{job.id}")
            self._inflight[job.id] = task
            task.add_done_callback(functools.partial(self._finished, job.id))

    def _finished(self, job_id: str, _task: asyncio.Task[None]) -> None:
        self._inflight.pop(job_id, None)
        self._handles.pop(job_id, None)
        with self._furthest_lock:
            self._furthest.pop(job_id, None)
        self._cancel_asked.discard(job_id)
        self.ended(job_id)
        self._wake.set()

    def _problem(self, status: int, slug: str, title: str, detail: str,
                 **extra: Any) -> dict[str, Any]:  # fmt: skip
        return problem_dict(self.settings.problem_base_uri, status=status, slug=slug,
                            title=title, detail=detail, instance=None, **extra)  # fmt: skip

    async def _run(self, job: queue.ClaimedJob) -> None:
        generation = self.executor.generation
        if job.attempts > self.settings.max_attempts:  # its servers died during each attempt
            detail = f"The job's server stopped during each of {job.attempts - 1} attempt(s)."
            await self._fail(job, self._problem(500, "worker-died", "Worker died", detail,
                                                attempts=job.attempts - 1))  # fmt: skip
            return
        if job.kind == JobKind.MONTE_CARLO:  # chunks over the pool, not one worker call
            await self._run_monte_carlo(job, generation)
            return
        try:  # a job of any other kind is one run_job call on a worker (app.worker.JobCall)
            resolve(job.kind)
        except UnknownJobKindError as exc:
            await self._fail(job, self._problem(500, "unknown-job-kind", "Unknown job kind",
                                                str(exc)))  # fmt: skip
            return
        fn = JobCall(JobKind(job.kind))
        try:
            handle = self.executor.submit(fn, job.payload, runs=int(job.payload.get("runs", 1)))
            self._handles[job.id] = handle
            if job.id in self._cancel_asked:
                handle.cancel()
            done, _ = await asyncio.wait({handle.future}, timeout=self.settings.job_time_limit_s)
            if not done:
                await self._time_limit(job, handle, generation)
                return
            out = handle.future.result()
        except BrokenProcessPool:
            await self._broken(job, generation)
        except Exception as exc:  # a worker function must return errors as values
            _log.exception("job %s failed on its worker", job.id)
            await self._fail(job, self._problem(500, "engine-error", "Engine error",
                                                f"{type(exc).__name__}: {exc}"))  # fmt: skip
        else:
            await self._store(job, out)

    async def _run_monte_carlo(self, job: queue.ClaimedJob, generation: int) -> None:
        """Chunks over the pool, each stored as it ends (``app.montecarlo.runner``)."""
        try:
            await montecarlo_runner.run_job(self, job)
        except TimeoutError:  # a chunk over the time limit: its worker cannot be stopped
            self.metrics.events["timed_out"] += 1
            detail = f"A chunk took longer than {self.settings.job_time_limit_s:g} s."
            await self._fail(job, self._problem(504, "time-limit", "Time limit exceeded", detail))
            self._deliberate.add(generation)
            await self._restart(generation)
        except BrokenProcessPool:
            await self._broken(job, generation)

    async def _time_limit(self, job: queue.ClaimedJob, handle: RunHandle,
                          generation: int) -> None:  # fmt: skip
        self.metrics.events["timed_out"] += 1
        limit = self.settings.job_time_limit_s
        await self._fail(job, self._problem(504, "time-limit", "Time limit exceeded",
                                            f"The run took longer than {limit:g} s."))  # fmt: skip
        if handle.cancel():
            done, _ = await asyncio.wait({handle.future}, timeout=self.settings.cancel_grace_s)
            # The kernel stopped and the worker is free (its answer is dropped), unless the
            # worker died meanwhile: then the pool is broken and restarts below.
            if done and not isinstance(handle.future.exception(), BrokenProcessPool):
                return
        self._deliberate.add(generation)
        await self._restart(generation)

    async def _broken(self, job: queue.ClaimedJob, generation: int) -> None:
        if generation in self._deliberate:  # killed by us for another job's time limit
            await asyncio.to_thread(queue.requeue, self.sessions, job.id, count_attempt=False,
                                    owner=self.owner)  # fmt: skip
            return
        self.metrics.events["worker_died"] += 1
        if await self._restart(generation):
            self.metrics.events["pool_restarted"] += 1
        if job.attempts < self.settings.max_attempts:
            self.metrics.events["retried"] += 1
            await asyncio.to_thread(queue.requeue, self.sessions, job.id, count_attempt=True,
                                    owner=self.owner)  # fmt: skip
            return
        detail = f"The worker process died during each of {job.attempts} attempt(s)."
        await self._fail(job, self._problem(500, "worker-died", "Worker died", detail,
                                            attempts=job.attempts))  # fmt: skip

    async def _restart(self, generation: int) -> bool:
        try:
            return await self.executor.restart(generation)
        except Exception:  # the job's outcome is still recorded; readiness shows the pool
            _log.exception("worker pool restart failed")
            return False

    async def _store(self, job: queue.ClaimedJob, out: dict[str, Any]) -> None:
        if out.get("cancelled"):
            self.metrics.events["cancelled_on_worker"] += 1
            await asyncio.to_thread(queue.cancel_running, self.sessions, job.id,
                                    owner=self.owner)  # fmt: skip
            return
        err = out.get("error")
        if err is None:
            hook = SUCCESS_HOOKS.get(job.kind)
            if await asyncio.to_thread(queue.succeed, self.sessions, job.id, out, hook,
                                       owner=self.owner):  # fmt: skip
                self.metrics.events["succeeded"] += 1
                self.metrics.observe_run(float(out["run_time_s"]))
                steps = int(out["summary"].get("steps") or 0)
                if steps > 1000:
                    rate = float(out["run_time_s"]) / steps
                    self.sec_per_step = 0.7 * self.sec_per_step + 0.3 * rate
            return
        if err["kind"] == "invalid_parameter":
            exc = InvalidInputError.from_engine(
                InvalidParameterError(err["field"], err["reason"]), ["body"]
            )
            problem = self._problem(422, exc.slug, exc.title, exc.detail,
                                    errors=[e.model_dump() for e in exc.errors])  # fmt: skip
        else:
            problem = self._problem(500, "engine-error", "Engine error", err["reason"])
        await self._fail(job, problem)

    async def _fail(self, job: queue.ClaimedJob, problem: dict[str, Any]) -> None:
        if await asyncio.to_thread(queue.fail, self.sessions, job.id, problem,
                                     owner=self.owner):  # fmt: skip
            self.metrics.events["failed"] += 1
