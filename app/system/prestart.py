"""Worker processes started before the server's own imports (issue 15).

``mission-energy serve`` spends ~2-3 s importing the web app (FastAPI, SQLAlchemy, the routers)
and migrating the database before the lifespan starts the executor; a spawned worker spends
~1-2 s importing numpy, numba, the engine and the job functions before it can load or compile
a kernel. :func:`prestart`, called by ``serve`` before it imports the app, spawns the workers at
once so that both happen side by side, and each worker, as soon as its imports are done, loads
the kernels (warm cache) or compiles its share of them (cold cache) (:func:`early`);
:class:`app.executor.LocalProcessExecutor` takes the pool (:func:`take`) at its start, compiles
the rest of the kernels in it (cold) and waits until each worker is warm.

This module imports nothing of the app: the workers' initializer (:func:`init_worker`) imports
:mod:`app.worker` in the worker only. A pool nobody takes (e.g. the server failed to start) is
harmless: its workers exit with the server (:mod:`app.lifeline`).
"""

from __future__ import annotations

import multiprocessing as mp
import os
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

__all__ = ["Early", "early", "init_worker", "make_pool", "prestart", "take"]

#: A prestarted pool and its :func:`early` tasks.
Early = tuple[ProcessPoolExecutor, list[Future[dict[str, Any]]]]

_pool: tuple[int, ProcessPoolExecutor, list[Future[dict[str, Any]]]] | None = None


def init_worker(parent_pid: int, warm: bool) -> None:
    """A worker's initializer: :func:`app.worker.init_worker` (the lifeline; warm if asked)."""
    from app.worker import init_worker as init

    init(parent_pid, warm)


def early(index: int, processes: int, warm: bool = True) -> dict[str, Any]:
    """Prestarted worker ``index``'s first task (of ``processes``), run once its imports are
    done while the server still imports: on a warm numba cache (the server's own check,
    :func:`app.system.kernels.inspect_cache`) load the kernels (``{"warm": True}``); on a cold
    one compile kernel group ``index`` (its :func:`app.system.warmup.warm_group` report) if
    ``index`` is below the server's number of compile processes; else nothing (``{}``). The
    server takes these results as the first groups of its compile
    (:func:`app.system.warmup.compile_in`) and compiles any other group itself. Not ``warm``
    (``Settings.warm_up`` off): nothing."""
    from app import worker
    from app.system import kernels, warmup

    if not warm:
        return {}

    state = kernels.inspect_cache()
    if state.warm:
        worker.warm_up()
        return {"warm": True}
    names = list(warmup.GROUPS)
    if state.writable and index < warmup.compile_processes(min(len(names), processes)):
        return warmup.warm_group(names[index])
    return {}


def make_pool(processes: int, warm: bool) -> ProcessPoolExecutor:
    """A pool of ``processes`` spawned workers of this process (none started yet); ``warm``:
    each warms the kernels as it starts (else a ping does, ``app.worker.warm_report``)."""
    return ProcessPoolExecutor(processes, mp_context=mp.get_context("spawn"),
                               initializer=init_worker, initargs=(os.getpid(), warm))  # fmt: skip


def prestart(processes: int, warm: bool = True) -> None:
    """Start ``processes`` workers now (a spawned pool starts one per submission while none is
    idle: :func:`early` each; ``warm``: ``Settings.warm_up``)."""
    global _pool
    pool = make_pool(processes, warm=False)
    futures = [pool.submit(early, i, processes, warm) for i in range(processes)]
    _pool = (processes, pool, futures)


def take(processes: int) -> Early | None:
    """The pool :func:`prestart` started and its :func:`early` tasks, once, if it has
    ``processes`` workers (else it is shut down and None)."""
    global _pool
    if _pool is None:
        return None
    (n, pool, futures), _pool = _pool, None
    if n != processes:
        pool.shutdown(wait=False, cancel_futures=True)
        return None
    return pool, futures
