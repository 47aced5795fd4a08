"""Worker processes started before the server's own imports (issue 15).

``mission-energy serve`` spends ~2-3 s importing the web app (FastAPI, SQLAlchemy, the routers)
and migrating the database before the lifespan starts the executor; a spawned worker spends
~1-2 s importing numpy, numba, the engine and the job functions before it can load or compile
a kernel. :func:`prestart`, called by ``serve`` before it imports the app, spawns the workers at
once so that both happen side by side; :class:`app.executor.LocalProcessExecutor` takes the pool
(:func:`take`) at its start, then compiles the kernels in it (cold cache) or warms it (warm).

This module imports nothing of the app: the workers' initializer (:func:`init_worker`) imports
:mod:`app.worker` in the worker only. A pool nobody takes (e.g. the server failed to start) is
harmless: its workers exit with the server (:mod:`app.lifeline`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor

__all__ = ["init_worker", "make_pool", "prestart", "take"]

_pool: tuple[int, ProcessPoolExecutor] | None = None


def init_worker(parent_pid: int, warm: bool) -> None:
    """A worker's initializer: :func:`app.worker.init_worker` (the lifeline; warm if asked)."""
    from app.worker import init_worker as init

    init(parent_pid, warm)


def _pid() -> int:
    return os.getpid()


def make_pool(processes: int, warm: bool) -> ProcessPoolExecutor:
    """A pool of ``processes`` spawned workers of this process (none started yet); ``warm``:
    each warms the kernels as it starts (else a ping does, ``app.worker.warm_report``)."""
    return ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(), warm))  # fmt: skip


def prestart(processes: int) -> None:
    """Start ``processes`` workers now, not warmed (a spawned pool starts one per submission
    while none is idle: one no-op each)."""
    global _pool
    pool = make_pool(processes, warm=False)
    for _ in range(processes):
        pool.submit(_pid)
    _pool = (processes, pool)


def take(processes: int) -> ProcessPoolExecutor | None:
    """The pool :func:`prestart` started, once, if it has ``processes`` workers (else it is
    shut down and None)."""
    global _pool
    if _pool is None:
        return None
    (n, pool), _pool = _pool, None
    if n != processes:
        pool.shutdown(wait=False, cancel_futures=True)
        return None
    return pool
