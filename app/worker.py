"""Code that runs inside worker processes: start, warm-up, ping and the one job entry point.

Every job goes through :func:`run_job` (``kind`` -> the function registered with
``app.jobs.registry.job``), in the local process pool and on Dask workers alike; the executor
gets a :class:`JobCall`, a picklable ``fn(payload)`` bound to a kind. Importing this module
imports every feature's jobs module, so a freshly spawned
worker has the whole registry before its first job. Functions here are top-level so that a
spawned process can unpickle them; the API process does all database work.

A worker notes when its process started, when its imports were done (:func:`init_worker` runs
then) and when its warm-up ended: :func:`warm_report` gives them to the executor, which logs
them (where a start's time goes, issue 15).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

# The feature jobs modules, imported here and only here: importing them registers their job
# functions (@job), so a spawned or Dask worker has the whole registry before its first job.
import app.calibration.jobs
import app.flightlogs.jobs
import app.montecarlo.jobs
import app.predictions.jobs
import app.sweeps.jobs  # noqa: F401
from app.jobs.registry import JobKind, error_of, resolve
from app.lifeline import die_with_parent
from app.system import later
from app.system.kernels import worker_report
from app.system.warmup import warm_all
from engine import use_quad

__all__ = ["JobCall", "init_worker", "ping", "run_job", "warm_report", "warm_up"]

#: This process's start (s since the epoch), when its imports were done (``init_worker``
#: began) and when its warm-up ended; None until then.
_TIMES: dict[str, float | None] = {"process": None, "imported": None, "warm": None}


def _process_start() -> float | None:
    """When this process started (s since the epoch; Linux ``/proc``: its age in clock ticks
    against the uptime, 10 ms steps); None elsewhere."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return time.time() - (uptime - ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):  # pragma: no cover (not Linux)
        return None


def init_worker(parent_pid: int, warm: bool) -> None:
    """A worker's start: exit with the server (:mod:`app.lifeline`), then warm when asked."""
    _TIMES["imported"] = time.time()
    _TIMES["process"] = _process_start()
    die_with_parent(parent_pid)
    if warm:
        warm_up()


def warm_up() -> None:
    """Compile (or load from the numba cache) every kernel a request can reach: one tiny call
    of each group of :mod:`app.system.warmup` (single run with its go / no-go, block of lanes,
    open loop). Batches here fly no 4-lane calls (``engine.batch.use_quad``) until the 4-lane
    kernel is in the cache: it is compiled after ``/ready``, in the background
    (:mod:`app.system.later`; before, it would push a fresh clone's first start past 30 s);
    where the marker lists it (a warm start) it is loaded now and 4-lane calls turned on, else
    :func:`run_job` watches for it."""
    use_quad(False)
    warm_all()
    later.load_now()
    _TIMES["warm"] = time.time()


def warm_report() -> dict[str, Any]:
    """Warm this worker if it is not yet (:func:`warm_up`: a process that compiled some kernel
    groups loads the others; one that is warm runs each group's tiny call again, a few ms);
    then its :func:`app.system.kernels.worker_report` with ``times`` (:data:`_TIMES`)."""
    if _TIMES["warm"] is None:
        warm_up()
    return worker_report() | {"times": dict(_TIMES), "later": later.loaded()}


def ping() -> int:
    """The worker's process id (used to check a worker is up and warm)."""
    return os.getpid()


def run_job(kind: str, payload: dict[str, Any]) -> dict[str, Any]:
    """Run the job function of ``kind`` (a :class:`JobKind` or its stored string) on
    ``payload``; raises ``app.jobs.registry.UnknownJobKindError`` for a kind without one.

    Whatever the job function raises comes back as an error value (``error_of``), so that no
    input can take its worker down with an exception the server cannot unpickle.
    """
    fn = resolve(kind)
    later.poll()  # the later kernel groups compiled meanwhile: load them beside this job
    try:
        return fn(payload)
    except Exception as exc:
        return error_of(exc)


@dataclass(frozen=True)
class JobCall:
    """``run_job(kind, payload)`` as a picklable one-argument function (what executors run)."""

    kind: JobKind

    @property
    def __name__(self) -> str:  # the Dask executor names its tasks after the function
        return f"job-{self.kind.value}"

    def __call__(self, payload: dict[str, Any]) -> dict[str, Any]:
        return run_job(self.kind, payload)
