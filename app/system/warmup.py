"""Warming the numba kernels: every kernel a request can reach, in groups that compile apart.

A request reaches three groups of compiled entry points (``engine.core``), warmed before
``/ready`` (:data:`GROUPS`), and a fourth compiled after it, in the background (:data:`LATER`,
:mod:`app.system.later`):

- ``block``: ``fly_block``, the 16-lane block kernel (batches, Monte-Carlo, sweeps, the point
  of no return);
- ``single``: ``fly``, one run alone (every prediction, a batch's left-over runs), the
  turbulence filter ``dryden_ned``, and ``hover_power`` and ``hover_discharge`` (every
  prediction's go / no-go, ``engine.feasibility``: the endurance kernels; they share the
  one-lane callees, so they compile with it);
- ``open_loop``: ``open_loop_kernel`` (flight-log validation and calibration replay a logged
  motion) and ``forward_flight_corrections`` (calibration);
- ``quad`` (later): ``fly_quad``, the 4-lane kernel (a batch's runs left over from its blocks,
  batches of a few runs: ``engine.batch.work_plan``); workers fly 4-lane calls only once it is
  in the cache (``engine.use_quad``).

Each group is one tiny call of the public engine function; numbers (dt, wind, masses) are not
part of a compiled signature, so a tiny flight at dt = 10 ms compiles what a long one at 1 ms
runs (``tests/app/test_cold_start.py`` checks that requests after the warm-up compile nothing).
The groups share only small callees (``derivatives`` is compiled per lane count, 1 or 16), so
they compile in parallel processes (:func:`compile_groups`, used by the server on a cold cache);
``engine._jit`` makes their concurrent writes to the cache folder safe.

Cost of each group's first call on an empty cache, measured one after another in one process
(``python tests/benchmarks/bench_service.py --compile-profile``, docs/benchmarks.md): the block
and the single-run kernel are most of it; :data:`GROUPS` lists the costliest first, so that
with fewer processes than groups the short ones fill in at the end.
"""

from __future__ import annotations

import asyncio
import logging
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from app.system.kernels import CacheState, record_compile, worker_report

__all__ = ["GROUPS", "LATER", "compile_groups", "compile_in", "compile_processes", "log_group",
           "record", "specialised", "summarize", "warm_all", "warm_group"]

_log = logging.getLogger("app.executor")  # the executor's start: its log


def _block() -> None:
    from engine import LANES, M690A, MissionSpec, SimOptions, WindSpec, simulate_batch

    mission = MissionSpec(np.array([[0.0, 0.0, -2.0]]), return_to_start=False)
    wind = WindSpec(speed_m_s=1.0, turbulence=True)
    simulate_batch(mission, [M690A] * LANES, [wind] * LANES, SimOptions(dt_s=0.01), threads=1)


def _quad() -> None:
    # One 4-lane call (engine.batch.work_plan of QUAD_LANES runs on one thread), whatever
    # use_quad says in this process: turned on for the call, then back as it was.
    from engine import (
        M690A,
        QUAD_LANES,
        MissionSpec,
        SimOptions,
        WindSpec,
        simulate_batch,
        use_quad,
    )

    mission = MissionSpec(np.array([[0.0, 0.0, -2.0]]), return_to_start=False)
    wind = WindSpec(speed_m_s=1.0, turbulence=True)
    before = use_quad(True)
    try:
        simulate_batch(mission, [M690A] * QUAD_LANES, [wind] * QUAD_LANES, SimOptions(dt_s=0.01),
                       threads=1)  # fmt: skip
    finally:
        use_quad(before)


def _single() -> None:
    from engine import M690A, MissionSpec, SimOptions, WindSpec, assess_feasibility, simulate

    mission = MissionSpec(np.array([[0.0, 0.0, -2.0]]), return_to_start=False)
    result = simulate(mission, M690A, WindSpec(speed_m_s=1.0, turbulence=True),
                      SimOptions(dt_s=0.01))  # fmt: skip
    assess_feasibility(result, M690A)  # the endurance kernels, as every prediction


def _open_loop() -> None:
    from engine import M690A, forward_flight_corrections, open_loop_power

    t = np.arange(8) * 0.1
    still = np.zeros((8, 3))
    open_loop_power(t, still, still, M690A)
    forward_flight_corrections(5.0, 14.0)


#: The groups, costliest first: name -> the call that compiles (or loads) them.
GROUPS: dict[str, Callable[[], None]] = {"block": _block, "single": _single,
                                          "open_loop": _open_loop}  # fmt: skip

#: The groups compiled after ``/ready``, in the background (:mod:`app.system.later`): ``quad``,
#: ``fly_quad``, the 4-lane kernel (batches of a few runs, a batch's runs left over from its
#: blocks: ``engine.batch.work_plan``): a whole kernel's compile (~19 s, docs/performance.md
#: §5d) that would put a fresh clone's first start past 30 s if it came before ``/ready``.
LATER: dict[str, Callable[[], None]] = {"quad": _quad}


def warm_group(name: str) -> dict[str, Any]:
    """Run group ``name``'s call in this process; what it compiled and loaded (signature keys
    ``module.function(signature)``), its pid, and the wall and CPU seconds it took."""
    before = worker_report(keys=True)
    began, t0, c0 = time.time(), time.monotonic(), time.process_time()
    (GROUPS[name] if name in GROUPS else LATER[name])()
    seconds, cpu_s = time.monotonic() - t0, time.process_time() - c0
    after = worker_report(keys=True)
    compiled = sorted(set(after["compiled_keys"]) - set(before["compiled_keys"]))
    loaded = sorted(set(after["loaded_keys"]) - set(before["loaded_keys"]))
    return {"group": name, "pid": after["pid"], "cache_dir": after["cache_dir"], "began": began,
            "seconds": seconds, "cpu_s": cpu_s, "compiled": len(compiled), "loaded": len(loaded),
            "compiled_keys": compiled, "loaded_keys": loaded}  # fmt: skip


def warm_all() -> None:
    """Every group in this process (a worker's warm-up: loads what the cache holds)."""
    for call in GROUPS.values():
        call()


def compile_processes(groups: int = len(GROUPS)) -> int:
    """Processes to compile ``groups`` groups in: one per CPU this process may run on."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover (not Linux)
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, groups))


def summarize(reports: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The warm-up's totals for the marker (``kernels.record_compile``).

    ``compiled``: signatures compiled, summed over processes (a callee two groups share is
    compiled by each: CPU work done); ``shared``: loaded from what another warm-up process
    had just compiled; ``loaded``: loaded from what the cache held before the warm-up. A warm-up
    that loaded nothing from before compiled everything: ``full``, a measure of the compile.
    """
    compiled: set[str] = set()
    for r in reports:
        compiled.update(r["compiled_keys"])
    loads = [k for r in reports for k in r["loaded_keys"]]
    before = sum(k not in compiled for k in loads)
    n_compiled = sum(r["compiled"] for r in reports)
    return {"compiled": n_compiled, "loaded": before, "shared": len(loads) - before,
            "full": before == 0 and n_compiled > 0,
            "processes": len({r["pid"] for r in reports})}  # fmt: skip


def specialised(reports: Sequence[dict[str, Any]]) -> dict[str, int]:
    """The kernel functions (``module.function``) the warm-up compiled more than twice, and how
    many signatures, over its processes (a signature two processes compiled counts once).

    Each kernel compiles once per lane count (1 and ``engine.LANES``: 2) but for a callee
    specialised on a literal argument (an index passed as a constant ``3`` is typed
    ``Literal[int](3)``: one compile per value, issue 15): ``autopilot._slew`` (8) and
    ``_shape`` (6) on purpose (docs/benchmarks.md: one shared compile of them flew a single
    run ~4 % slower); any other is a cold start's compile paid for nothing.
    """
    compiled: set[str] = set()
    for r in reports:
        compiled.update(r["compiled_keys"])
    counts = Counter(key.split("(", 1)[0] for key in compiled)
    return {name: n for name, n in sorted(counts.items()) if n > 2}


def compile_groups(pool: ProcessPoolExecutor,
                   names: Sequence[str] = tuple(GROUPS)) -> list[Any]:  # fmt: skip
    """Submit each group to ``pool`` (its processes take the next group when done)."""
    return [pool.submit(warm_group, name) for name in names]


async def compile_in(
    pool: ProcessPoolExecutor,
    processes: int,
    done: Callable[[dict[str, Any]], None] | None = None,
    started: Sequence[asyncio.Future[dict[str, Any]]] = (),
) -> list[dict[str, Any]]:
    """Run every group in ``pool``, at most ``processes`` at once, the next one given to the
    first process done; each group's :func:`warm_group` report (also passed to ``done`` as it
    comes). ``started``: group ``i`` (of :data:`GROUPS`) already submitted as ``started[i]``
    (``app.system.prestart.early``; a result that is not that group's report, i.e. the worker
    compiled nothing, puts the group back in the queue).

    A spawned pool starts a process per submission while none is idle, so a pool with room for
    more processes (the server's workers, when there are more of them than CPUs) starts only
    ``processes`` of them here; the server keeps them as workers (:mod:`app.executor`). An
    exception of a group is raised once it comes; the other groups are then left to the pool
    (the caller kills it).
    """
    names = list(GROUPS)
    group_of = dict(zip(started, names, strict=False))
    early = set(group_of)
    waiting = names[len(group_of):]
    running: set[asyncio.Future[dict[str, Any]]] = set(group_of)
    reports: list[dict[str, Any]] = []
    try:
        while waiting or running:
            while waiting and len(running) < processes:
                future = asyncio.wrap_future(pool.submit(warm_group, name := waiting.pop(0)))
                group_of[future] = name
                running.add(future)
            finished, running = await asyncio.wait(running, return_when=asyncio.FIRST_COMPLETED)
            failed = [exc for future in finished if (exc := future.exception()) is not None]
            if failed:
                raise failed[0]
            for future in finished:
                if (report := future.result()).get("group") != group_of[future]:
                    waiting.insert(0, group_of[future])  # an early task that compiled nothing
                    continue
                reports.append(report := report | {"early": future in early})
                if done is not None:
                    done(report)
    finally:
        for future in running:  # after a failure nobody awaits them
            future.add_done_callback(lambda f: f.cancelled() or f.exception())
    return reports


def log_group(r: dict[str, Any], t0: float) -> None:
    """Log a group's :func:`warm_group` report as the server's compile goes (``t0``: the
    executor's start, s since the epoch)."""
    _log.info("kernel group %s compiled in %.1f s by process %d (%d kernel signatures compiled, "
              "%d loaded from the cache), begun %+.1f s after the executor's start%s", r["group"],
              r["seconds"], r["pid"], r["compiled"], r["loaded"], r["began"] - t0,
              " (the worker's first task)" if r.get("early") else "")  # fmt: skip


def record(state: CacheState, compile_s: float,
           reports: Sequence[dict[str, Any]]) -> dict[int, int]:  # fmt: skip
    """After the server's compile (``compile_s`` s, the groups' ``reports``): write the warm
    marker (:func:`app.system.kernels.record_compile`, blocking I/O), log the totals; the
    signatures each process compiled (pid -> count)."""
    total = summarize(reports) | {"specialised": specialised(reports)}
    record_compile(state, compile_s, total)
    _log.info("kernels compiled in %.1f s by %d processes (%d kernel signatures compiled, %d "
              "loaded from an earlier cache, %d shared between them; more than 2 of %s)",
              compile_s, total["processes"], total["compiled"], total["loaded"], total["shared"],
              total["specialised"])  # fmt: skip
    compiled: dict[int, int] = {}
    for r in reports:
        compiled[r["pid"]] = compiled.get(r["pid"], 0) + r["compiled"]
    return compiled
