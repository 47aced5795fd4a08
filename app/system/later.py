"""Kernel groups compiled after ``/ready``, in the background, once per cache (issue 15).

The 4-lane kernel (``app.system.warmup.LATER``: ``quad``) makes a batch of a few runs fly
2-2.7x faster (docs/performance.md §5d), but its compile (~19 s) before ``/ready`` would put a
fresh clone's first start past 30 s. So:

- the server (:class:`Background`, started by :class:`app.executor.LocalProcessExecutor` once
  its workers are ready, warm-up on, writable cache) looks at the warm marker
  (:func:`app.system.kernels.later_groups`); if it lacks a later group, ONE spawned process
  (:func:`compile_later`; it dies with the server, ``app.lifeline``, and at ``shutdown``)
  compiles them into the cache at a lower priority (``nice`` 10: requests served meanwhile
  keep the CPUs first) and adds them to the marker (``kernels.record_later``); the server logs
  ``kernel group quad compiled in the background in X s by process P``;
- a worker (:func:`load_now`, from ``app.worker.warm_up``) keeps 4-lane calls off
  (``engine.use_quad(False)``) and, where the marker lists the later groups (a warm start),
  loads them at once and turns them on; one that started before they were compiled checks
  the marker at each job's start (:func:`poll`: its mtime, then its content) and once they are
  there loads them in ONE daemon thread, then turns 4-lane calls on: the job that noticed
  flies without them (but for the few ms of the tiny load call itself, where a 4-lane call of
  that job would find the kernel loaded or wait for the load; numba's compile lock), later
  jobs with them. A worker never compiles a later group: it loads only what the marker lists
  (the marker lives in the cache folder: a deleted cache has none, changed sources do not
  match it); a load that compiled all the same (cache files removed by hand) leaves 4-lane
  calls off and says so.

No request waits for the compile: it runs in its own process, beside the workers.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import sys
import threading
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from app.system import kernels, warmup
from app.system.pools import kill_pool
from engine import kernel_cache_dir, use_quad

__all__ = ["Background", "compile_later", "load_now", "loaded", "poll"]

_log = logging.getLogger("app.executor")

# --- in a worker ---------------------------------------------------------------------------

#: This worker's watch on the marker: whether to watch (its warm-up ran), the marker's mtime
#: last seen, the loading thread, and the later groups loaded (4-lane calls on).
_W: dict[str, Any] = {"watch": False, "mtime": None, "thread": None, "loaded": []}


def _worker_log() -> logging.Logger:
    # A spawned worker has no logging set up: its lines go to its stderr (the server's log).
    log = logging.getLogger("app.worker")
    if not log.handlers and not logging.getLogger().handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(levelname)s:     %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
        log.propagate = False
    return log


def _folder() -> Path:
    return kernel_cache_dir()


def _mtime() -> float | None:
    try:
        return kernels.marker_path(_folder()).stat().st_mtime
    except OSError:
        return None


def _listed() -> bool:
    return set(warmup.LATER) <= set(kernels.later_groups(_folder()))


def _load(background: bool) -> None:
    """Load the later groups; turn 4-lane calls on if none compiled."""
    reports = [warmup.warm_group(name) for name in warmup.LATER]
    compiled = sum(r["compiled"] for r in reports)
    n_loaded = sum(r["loaded"] for r in reports)
    log = _worker_log()
    when = "after the background compile" if background else "at the warm-up"
    if compiled:
        log.warning("worker %d: loading the later kernel groups %s compiled %d kernel "
                    "signatures (the cache lacks them): batches here fly no 4-lane calls",
                    os.getpid(), ", ".join(warmup.LATER), compiled)  # fmt: skip
        return
    use_quad(True)
    _W["loaded"] = list(warmup.LATER)
    if background:  # a warm-up's load is in the executor's worker line
        log.info("worker %d: kernel groups %s loaded %s in %.2f s (%d kernel signatures "
                 "loaded from the cache, 0 compiled): batches fly 4-lane calls", os.getpid(),
                 ", ".join(warmup.LATER), when, sum(r["seconds"] for r in reports),
                 n_loaded)  # fmt: skip


def load_now() -> None:
    """A worker's warm-up: 4-lane calls off; if the marker lists the later groups, load them
    now and turn them on; else watch the marker (:func:`poll`)."""
    use_quad(False)
    _W["watch"], _W["mtime"] = True, _mtime()
    if _W["mtime"] is not None and _listed():
        _load(background=False)


def poll() -> None:
    """At a job's start: if the marker changed since last seen and lists the later groups,
    load them in a daemon thread (once). A stat when nothing changed."""
    if not _W["watch"] or _W["loaded"] or _W["thread"] is not None:
        return
    mtime = _mtime()
    if mtime is None or mtime == _W["mtime"]:
        return
    _W["mtime"] = mtime
    if _listed():
        thread = threading.Thread(target=_load, args=(True,), name="load-later-kernels",
                                  daemon=True)  # fmt: skip
        _W["thread"] = thread
        thread.start()


def loaded() -> list[str]:
    """The later groups this worker loaded (its batches fly 4-lane calls)."""
    return list(_W["loaded"])


# --- in the background compile process -----------------------------------------------------


def compile_later() -> dict[str, Any]:
    """Compile the later groups into the cache (at ``nice`` 10) and list them in the marker;
    its report: pid, seconds, the groups' ``warm_group`` reports, ``recorded`` (False: the
    cache was not warm for these sources, nothing listed)."""
    with contextlib.suppress(OSError):
        os.nice(10)
    t0 = time.monotonic()
    reports = [warmup.warm_group(name) for name in warmup.LATER]
    recorded = kernels.record_later(_folder(), list(warmup.LATER))
    return {"pid": os.getpid(), "seconds": time.monotonic() - t0, "reports": reports,
            "recorded": recorded}  # fmt: skip


# --- in the server -------------------------------------------------------------------------


class Background:
    """The server's background compile of the later groups (at most one process at a time).

    ``new_pool``: a pool of one spawned process that dies with the server (the executor's:
    ``app.system.prestart.make_pool(1, warm=False)``)."""

    def __init__(self, new_pool: Callable[[], ProcessPoolExecutor]) -> None:
        self._new_pool = new_pool
        self._pool: ProcessPoolExecutor | None = None
        self._task: asyncio.Task[None] | None = None
        #: None (not started), ``compiling``, ``ready`` or ``failed``.
        self.status: str | None = None

    def start(self, folder: Path, t0: float) -> None:
        """Compile what the marker of ``folder`` lacks, in the background (``t0``: the
        executor's start, s since the epoch, for the log)."""
        if self._task is None or self._task.done():
            self._task = asyncio.create_task(self._run(folder, t0))

    async def _run(self, folder: Path, t0: float) -> None:
        missing = set(warmup.LATER) - set(await asyncio.to_thread(kernels.later_groups, folder))
        if not missing:
            self.status = "ready"
            return
        self.status = "compiling"
        pool = self._pool = self._new_pool()
        try:
            future = pool.submit(compile_later)  # starts the process
            pids = [p.pid for p in (getattr(pool, "_processes", None) or {}).values()]
            _log.info("compiling kernel groups %s in the background by process %s (batches fly "
                      "4-lane calls once done), begun %+.1f s after the executor's start",
                      ", ".join(sorted(missing)), ", ".join(map(str, pids)) or "?",
                      time.time() - t0)  # fmt: skip
            report = await asyncio.wrap_future(future)
        except Exception as exc:
            self.status = "failed"
            _log.warning("compiling the kernel groups %s in the background failed (%s: %s); "
                         "batches fly no 4-lane calls", ", ".join(sorted(missing)),
                         type(exc).__name__, exc)  # fmt: skip
            return
        finally:
            self._pool = None
            await asyncio.to_thread(kill_pool, pool)
        for r in report["reports"]:
            _log.info("kernel group %s compiled in the background in %.1f s by process %d (%d "
                      "kernel signatures compiled, %d loaded from the cache), done %+.1f s "
                      "after the executor's start", r["group"], r["seconds"], report["pid"],
                      r["compiled"], r["loaded"], time.time() - t0)  # fmt: skip
        if report["recorded"]:
            self.status = "ready"
        else:
            self.status = "failed"
            _log.warning("the numba cache %s was not warm for these kernels: the kernel groups "
                         "compiled in the background are not listed, no worker loads them",
                         folder)  # fmt: skip

    async def stop(self) -> None:
        """Kill the compile process (its cache writes are whole files; the marker lists the
        groups only once they are all written) and end the task."""
        task, self._task = self._task, None
        if task is not None and not task.done():
            task.cancel()  # its ``finally`` kills the process
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        pool, self._pool = self._pool, None
        if pool is not None:
            await asyncio.to_thread(kill_pool, pool)
        if self.status == "compiling":
            self.status = None

