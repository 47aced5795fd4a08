"""Job executors: where the dispatcher sends engine work.

:class:`JobExecutor` is the interface; :class:`LocalProcessExecutor` (a spawned
``ProcessPoolExecutor`` whose workers warm the numba kernels at start) is the default. Another
backend implements the same methods and is picked by ``Settings.executor``:
:class:`app.executor_dask.DaskExecutor` runs the jobs on a ``dask.distributed`` cluster.

Progress and cancel. ``submit`` returns a :class:`RunHandle`: its future, the simulated times
the run reports, and a cancel that stops the kernel. The local executor gives each run a
:class:`app.shm.ProgressBlock` (``payload["shared"]`` names it; the worker hands a view to
``engine.api.simulate(..., shared=...)``), so progress is exact and a cancel stops the kernel
within 1024 steps while the worker stays up. An executor on other machines cannot share memory;
it may either

- relay: the worker runs the kernel with a local array and a side thread that copies its
  times out and the cancel flag in (with Dask: a ``distributed.Variable`` per job written by
  the worker, a ``distributed.Event`` per job set by ``cancel``, polled every 0.1 s); or
- degrade: ``times_s`` returns None (the API then estimates progress from elapsed time and the
  expected run time) and ``cancel`` returns False (the run goes on, its result is dropped, and
  the worker is busy until it ends).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any, Protocol

from app import worker
from app.settings import ExecutorKind, Settings
from app.shm import ProgressBlock, sweep_stale
from app.system import kernels, later, prestart, warmup
from app.system.pools import kill_pool

__all__ = ["COMPILING", "LOADING", "STARTING", "JobExecutor", "LocalProcessExecutor", "LocalRun",
           "RunHandle", "make_executor"]  # fmt: skip

_log = logging.getLogger(__name__)

JobFunction = Callable[[dict[str, Any]], dict[str, Any]]

#: What starting workers are doing (``JobExecutor.phase``; ``/ready`` shows it while 503).
STARTING, COMPILING, LOADING = "starting_workers", "compiling_kernels", "loading_kernels"


class RunHandle(Protocol):
    """One run submitted to an executor."""

    #: Resolves to the job function's return value (or its exception, ``BrokenProcessPool``
    #: when the worker died). Await it without cancelling it (``asyncio.wait``): a cancelled
    #: wrapper does not stop the run.
    future: asyncio.Future[dict[str, Any]]

    def times_s(self) -> list[float] | None:
        """Simulated time (s) each of the run's simulations has reached; None: unknown."""

    def cancel(self) -> bool:
        """Ask the run to stop soon; False when this executor cannot stop a running job."""


class JobExecutor(Protocol):
    """What the dispatcher needs from an executor."""

    #: Which executor this is (``Settings.executor``), for ``/ready`` and ``/metrics``.
    kind: str
    #: Incremented each time the workers are replaced.
    generation: int
    #: Why the executor is not ready, when it knows (``/ready`` shows it); None otherwise.
    problem: str | None
    #: While the workers warm up: :data:`STARTING`, :data:`COMPILING` or :data:`LOADING`,
    #: with ``phase_detail`` in words (``/ready`` shows both); None otherwise.
    phase: str | None
    phase_detail: str | None

    @property
    def workers(self) -> int:
        """Worker processes (as last seen)."""

    @property
    def threads(self) -> int:
        """Threads the workers run jobs on (as last seen)."""

    @property
    def capacity(self) -> int:
        """Jobs that may run at once."""

    @property
    def ready(self) -> bool:
        """Workers are up and warm."""

    async def start(self) -> None:
        """Start the workers and wait until they are warm."""

    def submit(self, fn: JobFunction, payload: dict[str, Any], *, runs: int = 1) -> RunHandle:
        """Run ``fn(payload)`` on a worker; ``runs``: simulations it reports progress for."""

    async def restart(self, generation: int | None = None) -> bool:
        """Kill every worker (their jobs fail with ``BrokenProcessPool``) and start anew.

        With ``generation``, only if the workers are still of that generation (so that many
        jobs broken by one crash restart the pool once); returns whether it restarted.
        """

    async def shutdown(self) -> None:
        """Stop the workers, abandoning queued work."""

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers (empty when not applicable)."""


class LocalRun:
    """A run on the local pool with its shared-memory block.

    The block is released when the worker is done with it: when the run's future resolves
    (result, exception, worker death) or, at the latest, when the executor kills the pool.
    """

    def __init__(self, cf: Future[dict[str, Any]], block: ProgressBlock | None) -> None:
        self.block = block
        self.future: asyncio.Future[dict[str, Any]] = asyncio.wrap_future(cf)
        # A run abandoned at shutdown fails with BrokenProcessPool that nobody awaits any more.
        self.future.add_done_callback(lambda f: f.cancelled() or f.exception())

    def times_s(self) -> list[float] | None:
        """Simulated time (s) of each simulation of the run, as the kernel wrote it."""
        return None if self.block is None else self.block.times_s()

    def cancel(self) -> bool:
        """Raise the block's cancel flag: the kernel stops within 1024 steps."""
        return self.block is not None and self.block.cancel()


class LocalProcessExecutor:
    """A pool of ``processes`` spawned worker processes on this machine.

    Parameters
    ----------
    processes : int
        Number of worker processes.
    warm_up : bool
        Run :func:`app.worker.warm_up` as each worker's initializer.

    Kernels are compiled once, not once per worker: at :meth:`start`, when the numba cache is
    cold (:func:`app.system.kernels.inspect_cache`), one process per CPU (at most one per
    worker) compiles them into the cache, the kernel groups (:mod:`app.system.warmup`) shared
    out among them; those processes are the pool's first workers: each then loads the groups
    it did not compile (its dispatchers hold what it compiled), and a further worker starts and
    loads them all (about a second). On a warm cache every worker loads them as it starts. The
    log says which (``compiling kernels in N processes (first start; about N s)``, a line per
    group, or ``loading compiled kernels``), a line per worker (what it loaded and compiled,
    when it started, had its imports and was warm), then ``workers ready in X s``;
    :attr:`phase` tells ``/ready`` meanwhile. Once ready, the 4-lane kernel is compiled in the
    background, once per cache (:attr:`later`, :mod:`app.system.later`).
    """

    kind = "process"
    problem: str | None = None

    def __init__(self, processes: int, *, warm_up: bool = True) -> None:
        self.processes = processes
        self.generation = 0
        self._warm_up = warm_up
        self._pool: ProcessPoolExecutor | None = None
        self._ready = False
        self._lock = asyncio.Lock()
        self._blocks: set[ProgressBlock] = set()
        self._warming: ProcessPoolExecutor | None = None
        self.phase: str | None = STARTING
        self.phase_detail: str | None = "starting worker processes"
        #: Each worker's report when it was last found warm (:func:`app.worker.warm_report`).
        self.reports: list[dict[str, Any]] = []
        self._wall0 = time.time()  # the last start's (s since the epoch), for the log
        #: The compile of the later kernel groups after ``/ready`` (:mod:`app.system.later`).
        self.later = later.Background(lambda: prestart.make_pool(1, warm=False))
        self._folder: Path | None = None  # the cache the later groups go in (start: writable)

    @property
    def capacity(self) -> int:
        """Jobs that may run at once: one per process."""
        return self.processes

    @property
    def workers(self) -> int:
        """Worker processes."""
        return self.processes

    @property
    def threads(self) -> int:
        """Job threads: one per process."""
        return self.processes

    @property
    def ready(self) -> bool:
        """Workers are up and warm."""
        return self._ready and self._pool is not None

    def _new_pool(self, processes: int | None = None, *,
                  warm_up: bool | None = None) -> ProcessPoolExecutor:  # fmt: skip
        # Workers exit when this process dies (app.lifeline), then warm the kernels if asked.
        warm = self._warm_up if warm_up is None else warm_up
        return prestart.make_pool(processes or self.capacity, warm)

    async def _fill(self, pool: ProcessPoolExecutor) -> list[dict[str, Any]]:
        """Start every worker and wait until each one is warm; their reports.

        A spawned pool starts a worker per submission while none is idle, so the first round
        of pings starts them all; a ping goes to whichever worker is free, so it pings again
        until every worker has answered. The ping warms a worker that is not yet warm
        (:func:`app.worker.warm_report`: a compile process reused as a worker loads the groups
        it did not compile; a worker whose initializer warmed it only answers).
        """
        loop = asyncio.get_running_loop()
        ping = worker.warm_report if self._warm_up else kernels.worker_report
        seen: dict[int, dict[str, Any]] = {}
        while True:
            reports = await asyncio.gather(*[loop.run_in_executor(pool, ping)
                                             for _ in range(self.capacity)])  # fmt: skip
            seen.update((r["pid"], r) for r in reports)
            if len(seen) >= self.capacity:
                return list(seen.values())
            await asyncio.sleep(0.05)

    async def _compile_once(
        self, state: kernels.CacheState, early: prestart.Early | None
    ) -> tuple[ProcessPoolExecutor, dict[int, int]]:
        """Compile every kernel group (:mod:`app.system.warmup`) into the cold cache in the
        pool that then serves as the workers: one process per CPU (at most one per worker) at
        once (``early``: the workers ``serve`` started, compiling the first groups, else a new
        pool). Returns the pool and the signatures each of its processes compiled."""
        n = warmup.compile_processes(min(len(warmup.GROUPS), self.capacity))
        self.phase = COMPILING
        self.phase_detail = (f"compiling kernels in {n} process{'es' if n > 1 else ''} (first "
                             f"start; about {state.estimate_s:.0f} s)")  # fmt: skip
        _log.info("%s into %s; those processes then serve as workers", self.phase_detail,
                  state.folder)  # fmt: skip
        t0 = time.monotonic()
        pool, started = early or (self._new_pool(warm_up=False), [])  # not warmed: a ping does
        self._warming = pool
        base, reports = self.phase_detail, []

        def done(r: dict[str, Any]) -> None:
            reports.append(r)
            self.phase_detail = f"{base}; {len(reports)} of {len(warmup.GROUPS)} groups compiled"
            warmup.log_group(r, self._wall0)

        try:
            await warmup.compile_in(pool, n, done, [asyncio.wrap_future(f) for f in started[:n]])
        except BaseException:
            await asyncio.to_thread(kill_pool, pool)
            raise
        finally:
            self._warming = None
        compiled = await asyncio.to_thread(warmup.record, state, time.monotonic() - t0, reports)
        return pool, compiled

    async def _prepare(
        self, early: prestart.Early | None
    ) -> tuple[kernels.CacheState | None, ProcessPoolExecutor | None, dict[int, int]]:
        """Compile the kernels once if the cache is cold, in ``early`` (the workers ``serve``
        started before its imports, :mod:`app.system.prestart`) if given. Returns the cache
        (None: no usable cache), the pool to use (None: a new one) and the signatures each of
        its processes compiled."""
        state = await asyncio.to_thread(kernels.inspect_cache)
        if not state.writable:
            self.phase = COMPILING
            self.phase_detail = (f"compiling kernels in every worker (no writable cache; about "
                                 f"{state.estimate_s:.0f} s)")  # fmt: skip
            _log.warning("the numba cache folder %s is not writable (%s): every worker compiles "
                         "the kernels itself (about %.0f s); set NUMBA_CACHE_DIR to a writable "
                         "folder", state.folder, state.reason, state.estimate_s)  # fmt: skip
            return None, early and early[0], {}  # not warmed: each compiles at its first ping
        pool, compiled = early and early[0], dict[int, int]()
        if not state.warm:
            try:
                pool, compiled = await self._compile_once(state, early)
            except Exception:  # e.g. the process died: the workers compile, each for itself
                _log.exception("compiling the kernels in the warm-up processes failed")
                return None, None, {}
        self.phase, self.phase_detail = LOADING, "loading compiled kernels"
        if not compiled:
            _log.info("loading compiled kernels from %s into %d workers", state.folder,
                      self.capacity)  # fmt: skip
        else:
            more = max(0, self.capacity - len(compiled))
            _log.info("loading compiled kernels from %s: each of the %d compile processes loads "
                      "the groups it did not compile and serves as a worker; %d more start",
                      state.folder, len(compiled), more)  # fmt: skip
        return state, pool, compiled

    async def start(self) -> None:
        """Remove blocks a crashed server left, compile the kernels once if the numba cache is
        cold (in processes that then serve as workers), start the workers and wait until they
        are warm."""
        t0, wall0 = time.monotonic(), time.time()
        self._wall0 = wall0
        _log.info("starting %d worker processes", self.capacity)
        stale = await asyncio.to_thread(sweep_stale)
        if stale:
            _log.warning("removed %d shared-memory block(s) of dead servers", len(stale))
        async with self._lock:
            early = prestart.take(self.capacity)
            state, pool, compiled = (await self._prepare(early) if self._warm_up
                                     else (None, early and early[0], {}))  # fmt: skip
            self._pool = pool or self._new_pool()
            self.generation += 1
            try:
                reports = self.reports = await self._fill(self._pool)
            except Exception as exc:  # a worker died while warming: /ready says so
                self.phase = self.phase_detail = None
                self.problem = f"The worker processes failed to start: {type(exc).__name__}: {exc}"
                raise
            if self._warm_up:
                kernels.log_workers(reports, state, compiled, wall0)
            self._ready = True
            self.phase = self.phase_detail = None
        _log.info("workers ready in %.1f s (%d worker processes)", time.monotonic() - t0,
                  self.capacity)  # fmt: skip
        if state is not None and state.writable:  # warm-up on, one cache: compile them once
            self._folder = state.folder
            self.later.start(state.folder, wall0)

    def submit(self, fn: JobFunction, payload: dict[str, Any], *, runs: int = 1) -> LocalRun:
        """Run ``fn(payload)`` on a worker, with ``payload["shared"]`` naming its block."""
        if self._pool is None:
            raise RuntimeError("executor not started")
        try:
            block: ProgressBlock | None = ProgressBlock(1 + runs)
        except OSError:  # e.g. /dev/shm full: run it all the same, without progress or cancel
            _log.exception("no shared memory for a run; it reports no progress")
            block = None
        try:
            cf = self._pool.submit(fn, {**payload, "shared": block and block.ref()})
        except BaseException:
            if block is not None:
                block.close()
            raise
        if block is not None:
            self._blocks.add(block)

            def release(_: Future[dict[str, Any]], block: ProgressBlock = block) -> None:
                # On a pool thread; the block is thread-safe. Unlinked before it leaves the
                # set, so a shutdown racing with this callback still finds it.
                block.close()
                self._blocks.discard(block)

            cf.add_done_callback(release)
        return LocalRun(cf, block)

    def _release_blocks(self) -> None:
        # Every worker is dead: no block is in use, whether or not its callback has run yet.
        for block in list(self._blocks):
            block.close()
        self._blocks.clear()

    async def restart(self, generation: int | None = None) -> bool:
        """Kill every worker (their jobs fail with ``BrokenProcessPool``) and start anew."""
        async with self._lock:
            if generation is not None and generation != self.generation:
                return False
            self._ready = False
            self.phase, self.phase_detail = STARTING, "restarting worker processes"
            old, self._pool = self._pool, None
            if old is not None:
                await asyncio.to_thread(kill_pool, old)
            self._release_blocks()
            _log.warning("worker pool restarting (generation %d)", self.generation + 1)
            pool = self._new_pool()
            self.generation += 1
            self._pool = pool
            try:
                self.reports = await self._fill(pool)
            except Exception:  # a worker that dies while warming: try again on next restart
                _log.exception("worker pool failed to start")
                raise
            self._ready = True
            self.phase = self.phase_detail = self.problem = None
        if self._folder is not None:  # still compiling, or to retry one that failed
            self.later.start(self._folder, self._wall0)
        return True

    async def shutdown(self) -> None:
        """Stop the workers (and a process still compiling), abandoning queued work."""
        self._ready = False
        await self.later.stop()
        warming, self._warming = self._warming, None
        if warming is not None:
            await asyncio.to_thread(kill_pool, warming)
        pool, self._pool = self._pool, None
        if pool is not None:
            await asyncio.to_thread(kill_pool, pool)
        self._release_blocks()

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers."""
        procs = (getattr(self._pool, "_processes", None) or {}).values()
        return [p.pid for p in procs if p.pid is not None and p.is_alive()]


def make_executor(settings: Settings) -> JobExecutor:
    """The executor ``settings.executor`` names."""
    if settings.executor is ExecutorKind.process:
        return LocalProcessExecutor(settings.worker_processes, warm_up=settings.warm_up)
    if settings.executor is ExecutorKind.dask:
        from app.executor_dask import DaskExecutor  # the optional ``dask`` extra

        return DaskExecutor(settings.dask_scheduler,
                            connect_timeout_s=settings.dask_connect_timeout_s,
                            numba_cache_dir=settings.dask_numba_cache_dir,
                            warm_up=settings.warm_up)  # fmt: skip
    raise ValueError(f"unknown executor {settings.executor!r}")  # pragma: no cover
