"""Monte-Carlo benchmark: 100 runs of the reference long mission (scenario ``long-survey-all``).

* through ``engine.montecarlo.run_monte_carlo`` in this process with numba's threads
  (``--threads``, 2 by default): at dt = 1 ms (issue 6 target: at most 30 s wall on the 2-core
  machine) and at dt = 10 ms (target: at least 25 runs/s);
* through the service (``mission-energy serve`` with 2 worker processes, one thread each, the
  job split into chunks over them), from ``POST /v1/predictions`` to the results, at 10 ms and
  (``--service-full``) at 1 ms.

Run ``python tests/benchmarks/bench_montecarlo.py [--runs 100] [--json] [--skip-full]
[--skip-service]``. Figures are wall-clock times of one warm run each; on a shared machine
they move with the load, so the script prints the load average beside them. ``--json`` also
prints the issue 15 figures: ``mc100_dt1ms_s`` and ``mc100_fast_s`` (wall, the engine in this
process; named for 100 runs, flown with ``--runs``), ``ns_per_run_step`` (CPU time of the
dt = 1 ms engine run per run-step and core: CPU seconds over all threads / run-steps flown,
which moves less with other processes' load than the wall time) and ``load_average``, and
``peak_rss_10ms_mib``, the process's peak resident memory after the dt = 10 ms run.

``--stages DT`` instead times the stages of one ``run_monte_carlo`` at step DT (2 threads): the
stage functions wrapped (the kernels ``fly_block``, ``fly_quad`` and ``fly``, ``prepare_run``,
the turbulence, ``simulate_batch``), each call's thread, wall interval and thread CPU time
recorded; it prints what the main thread did before the first kernel started and after the
last ended (serial: nothing else runs then), the per-stage totals by thread, and each thread's
kernel calls in order (is the end balanced?), and ``before_first_kernel``: per stage and
thread, the calls that started before the first kernel, their first start and last end (s). It
works on an older engine too (``PYTHONPATH`` as above).
``--turbulence`` times the Dryden filter of one long-survey run (the first run's plan): the
one-pass ``dryden_ned`` against ``dryden_series`` then ``body_to_ned``, best of 30, thread CPU,
and into a fresh 16-run buffer (page faults). ``--inputs`` times the Monte-Carlo's main-thread
checks of 100 runs' inputs (``draw_runs``, ``RunTable.inputs``, ``band_grid``), best of 5.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from bench_service import _start, _stop  # the script's folder is on sys.path

from app.client import Client
from engine.api import FAST_OPTIONS, SimOptions
from engine.core.loop import LANES, QUAD_LANES
from engine.mcstats import describe
from engine.montecarlo import run_monte_carlo
from engine.presets import M690A
from engine.scenarios import SCENARIOS

SCENARIO = SCENARIOS["long-survey-all"]


def _cpu_s() -> float:
    """CPU time of this process, every thread, user + system (s)."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def engine_run(runs: int, dt_s: float, threads: int) -> dict[str, float]:
    """Fly ``runs`` runs in this process; wall and CPU time, and the energy statistics."""
    spec = SCENARIO.spec(runs=runs)
    t0, c0 = time.perf_counter(), _cpu_s()
    result = run_monte_carlo(SCENARIO.mission, M690A, SCENARIO.wind, SimOptions(dt_s=dt_s), spec,
                             threads=threads)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
    energy = describe(result.result("energy_j"))
    completed = result.outcomes.count("completed")
    run_steps = float(result.result("flight_time_s").sum()) / dt_s  # steps flown, all runs
    return {"wall_s": wall, "cpu_s": cpu, "runs_per_s": runs / wall, "completed": completed,
            "run_steps": run_steps, "ns_per_run_step": cpu / run_steps * 1e9,
            "energy_mean_j": energy["mean"] or 0.0,
            "energy_std_j": energy["std"] or 0.0}  # fmt: skip


def service_run(runs: int, dt_values: list[float], workers: int) -> dict[float, dict[str, float]]:
    """Submit one Monte-Carlo job per dt to a fresh server; wall time submit -> results."""
    body = {"mission": {"type": "reference", "name": "long-survey"},
            "monte_carlo": {"runs": runs, "scenario": SCENARIO.name}}  # fmt: skip
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        proc, url, _ = _start(Path(tmp), workers=workers)
        try:
            with Client(url, timeout_s=600.0) as api:
                for dt_s in dt_values:
                    t0 = time.perf_counter()
                    job = api.predict({**body, "options": {"dt_s": dt_s}})
                    job = api.wait_for_job(job.id, timeout_s=3600.0, poll_s=0.05)
                    res = api.monte_carlo(job.id)
                    wall = time.perf_counter() - t0
                    assert job.status == "succeeded", job
                    out[dt_s] = {"wall_s": wall, "runs_per_s": runs / wall, "chunks": res.chunks,
                                 "engine_s": res.run_time_s}  # fmt: skip
        finally:
            _stop(proc)
    return out


def measure(runs: int, threads: int, full: bool, service: bool,
            service_full: bool) -> dict[str, object]:  # fmt: skip
    """All figures."""
    # Compile or load the kernels, warm this process: 20 runs fly one 16-lane block and one
    # 4-lane call, the kernels that 100 runs fly (engine.workplan.plan_counts); 2 runs fly
    # two single runs, and the timed call then also loaded the block kernels from the cache.
    engine_run(min(runs, LANES + QUAD_LANES), 0.01, threads)
    load_before = os.getloadavg()[0]
    figures: dict[str, object] = {"runs": runs, "threads": threads, "cpus": os.cpu_count(),
                                  "load_before": load_before}  # fmt: skip
    figures["engine_10ms"] = engine_run(runs, FAST_OPTIONS.dt_s, threads)
    figures["mc100_fast_s"] = figures["engine_10ms"]["wall_s"]
    # Peak resident memory of this process so far (the warm-up and the 10 ms runs), MiB.
    figures["peak_rss_10ms_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    if full:
        figures["engine_1ms"] = engine_run(runs, 0.001, threads)
        figures["mc100_dt1ms_s"] = figures["engine_1ms"]["wall_s"]
        figures["ns_per_run_step"] = figures["engine_1ms"]["ns_per_run_step"]
    if service:
        dts = [0.01, 0.001] if service_full else [0.01]
        figures["service"] = {f"{dt:g}": v for dt, v in service_run(runs, dts, 2).items()}
    figures["load_after"] = os.getloadavg()[0]
    # The higher of the 1-minute load averages before and after: the figures' worst case.
    figures["load_average"] = max(load_before, os.getloadavg()[0])
    return figures


def _print(figures: dict[str, object]) -> None:
    print(f"{figures['runs']} runs of {SCENARIO.name}, {figures['cpus']} CPUs, "
          f"load average {figures['load_before']:.2f} -> {figures['load_after']:.2f}")  # fmt: skip
    for key, label in (("engine_1ms", "engine, dt = 1 ms"), ("engine_10ms", "engine, dt = 10 ms")):
        f = figures.get(key)
        if isinstance(f, dict):
            print(
                f"  {label:<22} {f['wall_s']:8.2f} s  {f['runs_per_s']:7.2f} runs/s  "
                f"{f['ns_per_run_step']:6.0f} ns CPU/run-step ({figures['threads']} threads, "
                f"{f['completed']} completed, energy "
                f"{f['energy_mean_j'] / 1e3:.1f} ± {f['energy_std_j'] / 1e3:.1f} kJ)"
            )
    service = figures.get("service")
    if isinstance(service, dict):
        for dt, f in service.items():
            print(
                f"  service, dt = {dt} s  {f['wall_s']:8.2f} s  {f['runs_per_s']:7.2f} runs/s  "
                f"(2 workers, {f['chunks']} chunks, {f['engine_s']:.1f} s engine)"
            )


def stage_profile(runs: int, dt_s: float, threads: int) -> dict[str, object]:
    """Stage timings of one ``run_monte_carlo`` (see the module's docstring, ``--stages``)."""
    import engine.api as api_mod
    import engine.batch as batch_mod
    import engine.montecarlo as mc_mod

    rec: list[tuple[int, str, float, float, float]] = []

    def wrap(owner: object, name: str, stage: str) -> None:
        func = getattr(owner, name)

        def timed(*args: object, **kwargs: object) -> object:
            t0, c0 = time.perf_counter(), time.thread_time()
            try:
                return func(*args, **kwargs)
            finally:
                rec.append((threading.get_ident(), stage, t0, time.perf_counter(),
                            time.thread_time() - c0))  # fmt: skip

        setattr(owner, name, timed)

    wrap(batch_mod, "fly_block", "kernel")
    wrap(batch_mod, "fly", "kernel")
    if hasattr(batch_mod, "fly_quad"):  # the 4-lane kernel (docs/performance.md §5d)
        wrap(batch_mod, "fly_quad", "kernel")
    wrap(batch_mod, "prepare_run", "prepare_run")
    wrap(mc_mod, "simulate_batch", "simulate_batch")
    if hasattr(batch_mod, "fill_turbulence"):  # turbulence made in the tasks' threads
        import engine.turbulence as turb_mod

        wrap(batch_mod, "fill_turbulence", "turbulence filter")
        wrap(turb_mod.NoiseBank, "take", "turbulence noise draws")
    else:  # made in prepare_run, on the main thread
        wrap(api_mod, "turbulence_ned", "turbulence draws and filter")
    options = SimOptions(dt_s=dt_s)

    def call(n: int) -> object:
        return mc_mod.run_monte_carlo(SCENARIO.mission, M690A, SCENARIO.wind, options,
                                      SCENARIO.spec(runs=n), threads=threads)  # fmt: skip

    call(2)  # compile or load the kernels
    rec.clear()
    load_before = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), _cpu_s()
    result = call(runs)
    wall, cpu = time.perf_counter() - t0, _cpu_s() - c0
    main = threading.get_ident()
    kernels = [r for r in rec if r[1] == "kernel"]
    first, last = min(r[2] for r in kernels), max(r[3] for r in kernels)
    stages: dict[str, list[float]] = {}
    for tid, stage, a, b, c in rec:
        total = stages.setdefault(f"{stage} ({'main' if tid == main else 'workers'})", [0, 0, 0])
        total[0] += 1
        total[1] += b - a
        total[2] += c
    per_thread: dict[str, list[list[float]]] = {}
    for tid, _stage, a, b, c in sorted(kernels, key=lambda r: r[2]):
        per_thread.setdefault(str(tid), []).append([round(a - first, 3), round(b - first, 3),
                                                    round(c, 3)])  # fmt: skip
    # Timeline up to the first kernel: per thread and stage, the calls that started before
    # it, and the first start and last end of those (s from the call's start).
    early: dict[str, list[float]] = {}
    names: dict[int, str] = {main: "main"}
    for tid, stage, a, b, _c in sorted(rec, key=lambda r: r[2]):
        if a <= first:
            who = names.setdefault(tid, f"worker {len(names)}")
            row = early.setdefault(f"{stage} ({who})", [0, a - t0, b - t0])
            row[0] += 1
            row[1], row[2] = min(row[1], a - t0), max(row[2], b - t0)
    return {"runs": runs, "dt_s": dt_s, "threads": threads, "wall_s": wall, "cpu_s": cpu,
            "before_first_kernel": {k: [int(v[0]), round(v[1], 4), round(v[2], 4)]
                                    for k, v in sorted(early.items(), key=lambda kv: kv[1][1])},
            "serial_before_first_kernel_s": first - t0, "kernels_first_to_last_s": last - first,
            "serial_after_last_kernel_s": t0 + wall - last,
            "stages": {k: {"calls": v[0], "wall_s": v[1], "thread_cpu_s": v[2]}
                       for k, v in sorted(stages.items())},
            "kernel_calls_per_thread": list(per_thread.values()),  # [start, end, cpu] each
            "energy_mean_j": float(result.result("energy_j").mean()),  # type: ignore[attr-defined]
            "load_before": load_before, "load_after": os.getloadavg()[0]}  # fmt: skip


def inputs_ms(reps: int = 5) -> dict[str, float]:
    """Best thread CPU (ms) of the main thread's checks before ``simulate_batch`` in a
    100-run Monte-Carlo: the draws, every run's inputs (``RunTable.inputs``: each vehicle
    validated) and the band grid."""
    from engine.montecarlo import band_grid, draw_runs

    spec, options = SCENARIO.spec(runs=100), SimOptions(dt_s=0.01)
    times = []
    for _ in range(reps):
        c0 = time.thread_time()
        table = draw_runs(spec, M690A, SCENARIO.wind, 100)
        [table.inputs(k) for k in range(100)]
        band_grid(SCENARIO.mission, M690A, options)
        times.append(time.thread_time() - c0)
    return {"mc100_inputs_ms": min(times) * 1e3, "load_average": os.getloadavg()[0]}


def turbulence_filter_ms(reps: int = 30) -> dict[str, float]:
    """Best thread CPU (ms) of the turbulence filter of the first long-survey run."""
    import numpy as np

    from engine.api import prepare_run
    from engine.core.wind import body_to_ned, dryden_ned, dryden_series
    from engine.navigation import flight_route
    from engine.turbulence import draw_noise

    route = flight_route(SCENARIO.mission, M690A)
    plan = prepare_run(SCENARIO.mission, route, M690A, SCENARIO.wind, SimOptions(), None,
                       draw_turbulence=False).turb_plan  # fmt: skip
    assert plan is not None
    noise = draw_noise(plan.seeds, plan.n)
    body, old, new = np.empty((plan.n, 3)), np.empty((plan.n, 3)), np.empty((plan.n, 3))
    f = (plan.ad, plan.ld, plan.c, plan.l0, noise)

    def best(call: Callable[[], None]) -> float:
        call()
        times = []
        for _ in range(reps):
            c0 = time.thread_time()
            call()
            times.append(time.thread_time() - c0)
        return min(times) * 1e3

    def two_passes() -> None:
        dryden_series(*f, body)
        body_to_ned(body, plan.cos_chi, plan.sin_chi, old)

    out = {"samples": plan.n, "series_then_rotation_ms": best(two_passes),
           "dryden_ned_ms": best(lambda: dryden_ned(*f, plan.cos_chi, plan.sin_chi, new)),
           "load_average": os.getloadavg()[0]}  # fmt: skip
    assert np.array_equal(old, new)
    # Into fresh memory, as a batch's first task per thread fills its buffer of 16 runs (44 MB
    # for the long survey: a fresh mapping each time): the first write of each page is a page
    # fault. Per run, the median of 5 buffers.
    fresh = []
    for _ in range(5):
        target = np.empty((16, plan.n, 3))
        c0 = time.thread_time()
        for j in range(16):
            dryden_ned(*f, plan.cos_chi, plan.sin_chi, target[j])
        fresh.append((time.thread_time() - c0) / 16)
        del target
    out["dryden_ned_fresh_memory_ms"] = float(np.median(fresh)) * 1e3
    return out


@pytest.mark.benchmark
def test_bench_montecarlo() -> None:
    figures = measure(20, 2, full=False, service=False, service_full=False)
    _print(figures)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--skip-full", action="store_true", help="no dt = 1 ms engine run")
    parser.add_argument("--skip-service", action="store_true")
    parser.add_argument("--service-full", action="store_true", help="also dt = 1 ms via HTTP")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--stages", type=float, metavar="DT", help="time the stages at step DT")
    parser.add_argument("--turbulence", action="store_true", help="time the Dryden filter")
    parser.add_argument("--inputs", action="store_true",
                        help="time the Monte-Carlo's checks of its runs' inputs")
    args = parser.parse_args()
    if args.turbulence:
        print(json.dumps(turbulence_filter_ms()))
        return
    if args.inputs:
        print(json.dumps(inputs_ms()))
        return
    if args.stages:
        print(json.dumps(stage_profile(args.runs, args.stages, args.threads)))
        return
    figures = measure(args.runs, args.threads, not args.skip_full, not args.skip_service,
                      args.service_full)  # fmt: skip
    if args.json:
        print(json.dumps(figures))
    else:
        _print(figures)


if __name__ == "__main__":
    main()
