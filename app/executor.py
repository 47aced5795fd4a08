"""Job executors: where the dispatcher sends engine work.

:class:`JobExecutor` is the interface; :class:`LocalProcessExecutor` (a spawned
``ProcessPoolExecutor`` whose workers warm the numba kernels at start) is the default. Another
backend (e.g. Dask) implements the same methods and is picked by ``Settings.executor``.
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Protocol

from app import worker
from app.settings import ExecutorKind, Settings

__all__ = ["JobExecutor", "LocalProcessExecutor", "make_executor"]

_log = logging.getLogger(__name__)


class JobExecutor(Protocol):
    """What the dispatcher needs from an executor."""

    #: Jobs that may run at once.
    capacity: int
    #: Incremented each time the workers are replaced.
    generation: int

    @property
    def ready(self) -> bool:
        """Workers are up and warm."""

    async def start(self) -> None:
        """Start the workers and wait until they are warm."""

    def submit(self, fn: Callable[[dict[str, Any]], dict[str, Any]],
               payload: dict[str, Any]) -> asyncio.Future[dict[str, Any]]:  # fmt: skip
        """Run ``fn(payload)`` on a worker."""

    async def restart(self, generation: int | None = None) -> bool:
        """Kill every worker (their jobs fail with ``BrokenProcessPool``) and start anew.

        With ``generation``, only if the workers are still of that generation (so that many
        jobs broken by one crash restart the pool once); returns whether it restarted.
        """

    async def shutdown(self) -> None:
        """Stop the workers, abandoning queued work."""

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers (empty when not applicable)."""


class LocalProcessExecutor:
    """A pool of ``processes`` spawned worker processes on this machine.

    Parameters
    ----------
    processes : int
        Number of worker processes.
    warm_up : bool
        Run :func:`app.worker.warm_up` as each worker's initializer.
    """

    def __init__(self, processes: int, *, warm_up: bool = True) -> None:
        self.capacity = processes
        self.generation = 0
        self._warm_up = warm_up
        self._pool: ProcessPoolExecutor | None = None
        self._ready = False
        self._lock = asyncio.Lock()

    @property
    def ready(self) -> bool:
        """Workers are up and warm."""
        return self._ready and self._pool is not None

    def _new_pool(self) -> ProcessPoolExecutor:
        init = worker.warm_up if self._warm_up else None
        return ProcessPoolExecutor(self.capacity, mp_context=mp.get_context("spawn"),
                                   initializer=init)  # fmt: skip

    async def _fill(self, pool: ProcessPoolExecutor) -> None:
        # Spawn start methods create workers on demand: one ping per worker starts them all.
        loop = asyncio.get_running_loop()
        pings = [loop.run_in_executor(pool, worker.ping) for _ in range(self.capacity)]
        await asyncio.gather(*pings)

    async def start(self) -> None:
        """Start the workers and wait until they are warm."""
        async with self._lock:
            self._pool = self._new_pool()
            self.generation += 1
            await self._fill(self._pool)
            self._ready = True

    def submit(self, fn: Callable[[dict[str, Any]], dict[str, Any]],
               payload: dict[str, Any]) -> asyncio.Future[dict[str, Any]]:  # fmt: skip
        """Run ``fn(payload)`` on a worker."""
        if self._pool is None:
            raise RuntimeError("executor not started")
        return asyncio.get_running_loop().run_in_executor(self._pool, fn, payload)

    async def restart(self, generation: int | None = None) -> bool:
        """Kill every worker (their jobs fail with ``BrokenProcessPool``) and start anew."""
        async with self._lock:
            if generation is not None and generation != self.generation:
                return False
            self._ready = False
            old, self._pool = self._pool, None
            if old is not None:
                await asyncio.to_thread(self._kill, old)
            _log.warning("worker pool restarting (generation %d)", self.generation + 1)
            pool = self._new_pool()
            self.generation += 1
            self._pool = pool
            try:
                await self._fill(pool)
            except Exception:  # a worker that dies while warming: try again on next restart
                _log.exception("worker pool failed to start")
                raise
            self._ready = True
            return True

    @staticmethod
    def _kill(pool: ProcessPoolExecutor) -> None:
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for proc in procs:
            if proc.is_alive():
                proc.kill()
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            proc.join(timeout=5)

    async def shutdown(self) -> None:
        """Stop the workers, abandoning queued work."""
        self._ready = False
        pool, self._pool = self._pool, None
        if pool is not None:
            await asyncio.to_thread(self._kill, pool)

    def worker_pids(self) -> list[int]:
        """Process ids of the live workers."""
        procs = (getattr(self._pool, "_processes", None) or {}).values()
        return [p.pid for p in procs if p.pid is not None and p.is_alive()]


def make_executor(settings: Settings) -> JobExecutor:
    """The executor ``settings.executor`` names."""
    if settings.executor is ExecutorKind.process:
        return LocalProcessExecutor(settings.worker_processes, warm_up=settings.warm_up)
    raise ValueError(f"unknown executor {settings.executor!r}")  # pragma: no cover
