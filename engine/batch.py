"""Many runs of one mission in one call: blocks of runs flown side by side (``simulate_batch``).

>>> from engine import simulate_batch, M690A, WindSpec
>>> batch = simulate_batch(mission, [M690A] * 32, [WindSpec(5.0)] * 32)  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
import queue
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from engine.api import (
    OFFSET_COLUMNS,
    OUTCOMES,
    MissionResult,
    RunInputs,
    SimOptions,
    WindSpec,
    check_offset,
    check_shared,
    first_horizon_s,
    nominal_duration_s,
    prepare_run,
    result_of,
    step_periods,
    time_limit_s,
)
from engine.core import layout as L
from engine.core.inputs import FlightConfig, flight_config, outputs, run_arrays
from engine.core.loop import LANES, QUAD_LANES, fly, fly_block, fly_quad
from engine.errors import InvalidParameterError
from engine.mission import MissionSpec, build_route
from engine.navigation import flight_route
from engine.turbulence import (
    NoiseBank,
    NoiseNeed,
    Streams,
    draw_streams,
    fill_turbulence,
    noise_need,
    steps_within,
)
from engine.vehicle import VehicleParams
from engine.workplan import QUAD_CALL_LANES, SINGLE_RUN_LANES, plan_counts, tail_beside

__all__ = ["BatchResult", "simulate_batch", "task_runs", "use_quad", "work_plan"]


@dataclass(frozen=True)
class BatchResult:
    """Runs of one mission flown side by side (:func:`simulate_batch`).

    Per-run figures are arrays with one value per run; ``series`` is (runs, rows, columns)
    with NaN rows after each run's ``n_rows``. ``result(i)`` is run ``i`` as a
    :class:`MissionResult`, the same as :func:`simulate` gives for that run alone.
    """

    status: NDArray[np.int64]
    reason_code: NDArray[np.int64]
    flight_time_s: NDArray[np.float64]
    energy_j: NDArray[np.float64]
    final_soc_pct: NDArray[np.float64]
    min_voltage_v: NDArray[np.float64]
    max_current_a: NDArray[np.float64]
    n_rows: NDArray[np.int64]
    series: NDArray[np.float64] = field(repr=False)
    summaries: NDArray[np.float64] = field(repr=False)
    route: NDArray[np.float64] = field(repr=False)
    vehicles: tuple[VehicleParams, ...] = field(repr=False)
    options: SimOptions = field(repr=False)
    #: Per-run state of charge at take-off (0-1), where given (``simulate_batch``).
    initial_socs: NDArray[np.float64] | None = field(default=None, repr=False)

    @property
    def outcomes(self) -> list[str]:
        """Outcome of each run (``completed``, ``battery_depleted`` ...)."""
        return [OUTCOMES[int(s)] for s in self.status]

    def __len__(self) -> int:
        return int(self.status.shape[0])

    def result(self, i: int) -> MissionResult:
        """Run ``i`` as a :class:`MissionResult`."""
        series = self.series[i, : int(self.n_rows[i])].copy()
        options = self.options
        if self.initial_socs is not None:
            options = replace(options, initial_soc=float(self.initial_socs[i]))
        return result_of(self.summaries[i], series, self.route, self.vehicles[i], options)


def _widths() -> dict[Callable[..., None], int]:
    # Looked up at each call (not a module constant): the kernels as this module names them now.
    return {fly: 1, fly_quad: QUAD_LANES, fly_block: LANES}


#: Whether this process's work plans may fly 4-lane calls (:func:`use_quad`).
_QUAD = [True]


def use_quad(enabled: bool) -> bool:
    """Let this process's batches fly 4-lane calls (``fly_quad``), or not; the setting before.

    On by default: a script compiles the 4-lane kernel (once, into the numba cache) at the
    first batch that uses it. The service's workers turn it off at their warm-up
    (``app.worker.warm_up``): its compile (~19 s) before ``/ready`` would push a fresh clone's
    first start past 30 s (docs/performance.md §5d); their plans then use 16-lane blocks and
    single runs only, and compile nothing. The server compiles it after ``/ready``, once, in a
    process of its own; a worker turns 4-lane calls back on once it has loaded it from the
    cache (``app.system.later``, docs/performance.md §5e).
    """
    before, _QUAD[0] = _QUAD[0], bool(enabled)
    return before


def work_plan(n_runs: int, threads: int = 1) -> list[tuple[Callable[..., None], int]]:
    """The kernel calls that fly ``n_runs`` runs on ``threads`` threads: (kernel, first run)
    pairs, the costliest first (the order the threads take them in): the 16-lane blocks
    (``fly_block``), 4-lane calls (``fly_quad``) and single runs (``fly``) of
    :func:`engine.workplan.plan_counts`, the last block or 4-lane call padded where its runs
    do not fill it. E.g. 100 runs: 6 blocks and a 4-lane call (on 1 or 2 threads); 8 runs: two
    4-lane calls; 16 runs on 2 threads: four 4-lane calls. No 4-lane call where
    :func:`use_quad` turned them off.
    """
    b, q, s = plan_counts(n_runs, threads, _QUAD[0])
    tasks: list[tuple[Callable[..., None], int]] = [(fly_block, i * LANES) for i in range(b)]
    r0 = b * LANES
    tasks += [(fly_quad, r0 + i * QUAD_LANES) for i in range(q)]
    r0 += q * QUAD_LANES
    return tasks + [(fly, r) for r in range(r0, r0 + s)]


def task_runs(kernel: Callable[..., None], r0: int, n_runs: int) -> tuple[int, int]:
    """The runs ``r0 .. r1 - 1`` that task (``kernel``, ``r0``) of :func:`work_plan` flies."""
    return r0, min(r0 + _widths()[kernel], n_runs)


def _cost(kernel: Callable[..., None]) -> float:
    """A call of ``kernel``, in lanes of a 16-lane block (:mod:`engine.workplan`)."""
    return {fly: SINGLE_RUN_LANES, fly_quad: QUAD_CALL_LANES, fly_block: float(LANES)}[kernel]


@dataclass(frozen=True)
class _Run:
    """What a task needs to prepare one run in its own thread (:func:`prepare_run`'s
    arguments, its time limit computed up front)."""

    mission: MissionSpec
    route: NDArray[np.float64]
    vehicle: VehicleParams
    wind: WindSpec
    options: SimOptions
    offset: NDArray[np.float64] | None
    scale: float
    t_max_s: float


class _Tasks:
    """The kernel calls of one batch (:func:`work_plan`), each preparing and flying its runs
    into views of the batch's outputs, with its runs' turbulence made where it flies.

    A task first prepares its runs (:func:`prepare_run`: the gains, the parameter vector,
    the turbulence filters; Python, but while one thread runs it the others fly: the kernels
    release the GIL), then fills their turbulence (the seeded draws of a :class:`NoiseBank`
    and the Dryden filter, both without the GIL) into a buffer of its thread, then flies them,
    then sets the rows after each run's end to NaN. Every run's inputs are checked (and its
    time limit and turbulence length known) before the first task starts
    (:func:`simulate_batch`). The buffers, one per thread (the widest call's runs x the longest
    turbulence), are reused from task to task instead of one array of every run's. The kernel
    writes its outputs into the batch's rows and progress slots from its first run on: the
    same numbers as one call over every run. With first horizons (``max_steps`` below
    ``full_steps``), the task then flies again the runs that reached them (:meth:`_again`).
    """

    def __init__(self, runs: list[_Run], needs: list[NoiseNeed | None],
                 max_steps: NDArray[np.int64], flight: FlightConfig,
                 out: NDArray[np.float64], summaries: NDArray[np.float64],
                 shared: NDArray[np.float64], slot0: int, workers: int,
                 full_steps: NDArray[np.int64] | None = None) -> None:  # fmt: skip
        self.runs = runs
        self.needs = needs
        self.noise = NoiseBank(needs)
        self.n_turb = max(0 if n is None else n.n for n in needs)
        self.max_steps = max_steps
        #: Each run's steps with all its turbulence, where ``max_steps`` (and ``needs``) are
        #: those of a first horizon (``simulate_batch(first_horizon=True)``).
        self.full_steps = max_steps if full_steps is None else full_steps
        self.flight, self.out, self.summaries = flight, out, summaries
        self.shared, self.slot0 = shared, slot0
        self.lanes = len(runs)  # at most: a task's runs (set_plan: the plan's widest call)
        self.buffers: queue.SimpleQueue[NDArray[np.float64]] = queue.SimpleQueue()
        for _ in range(workers):
            self.buffers.put(np.empty((0, 0, 3)))  # allocated by the first task that takes it

    def set_plan(self, tasks: Sequence[tuple[Callable[..., None], int]]) -> None:
        """The buffers for ``tasks`` (:func:`work_plan`): as many runs as the widest call's."""
        self.lanes = min(len(self.runs), max(_widths()[k] for k, _ in tasks))

    def fly(self, kernel: Callable[..., None], r0: int) -> None:
        """Prepare and fly the runs of the task (``kernel``, ``r0``) of :func:`work_plan`."""
        r0, r1 = task_runs(kernel, r0, len(self.runs))
        runs = [  # the turbulence only planned: filled below, in this thread
            prepare_run(r.mission, r.route, r.vehicle, r.wind, r.options, r.offset, r.scale,
                        draw_turbulence=False, t_max_s=r.t_max_s)
            for r in self.runs[r0:r1]
        ]  # fmt: skip
        turb = self.buffers.get()
        try:
            fresh = turb.shape[0] < self.lanes
            if fresh:
                turb = np.empty((self.lanes, self.n_turb, 3))
            buffer = turb

            def touch() -> None:
                # A fresh buffer's first writes are page faults (a long-survey run's fill
                # 1-4 ms into fresh memory against 0.65 ms into written memory here,
                # docs/performance.md §5b): taken while another thread draws the noise this
                # one waits for, instead of idling.
                if fresh:
                    buffer.fill(0.0)

            for j, run in enumerate(runs):
                plan, need = run.turb_plan, self.needs[r0 + j]
                if plan is not None and need is not None and need.n < plan.n:
                    plan = replace(plan, n=need.n)  # its first horizon
                fill_turbulence(plan, self.noise.take(plan, touch), turb[j])
                fresh = False
            self._kernel(kernel, r0, runs, turb[: r1 - r0], self.max_steps[r0:r1])
        finally:
            self.buffers.put(turb)
        self._again(kernel, r0, runs)
        for i in range(r0, r1):  # the output is np.empty: NaN after each run's last row
            self.out[i, int(self.summaries[i, L.Y_N_OUT]) :] = np.nan

    def fly_all(self, tasks: Sequence[tuple[Callable[..., None], int]]) -> None:
        """:meth:`fly` each of ``tasks`` in turn."""
        for kernel, r0 in tasks:
            self.fly(kernel, r0)

    def _kernel(self, kernel: Callable[..., None], r0: int, runs: list[RunInputs],
                turb: NDArray[np.float64], max_steps: NDArray[np.int64]) -> None:  # fmt: skip
        """Fly ``runs`` (the batch's runs from ``r0`` on) into their rows of the outputs."""
        r1 = r0 + len(runs)
        kernel(run_arrays(np.stack([r.state0 for r in runs]), np.stack([r.vp for r in runs]),
                          np.stack([r.gains for r in runs]),
                          np.stack([r.wind_mean for r in runs]), turb,
                          np.array([r.state0[L.S_PSI] for r in runs]),
                          np.stack([r.accel for r in runs]),
                          np.stack([r.landing for r in runs]), max_steps),
               self.flight,
               outputs(self.out[r0:r1], self.summaries[r0:r1], self.shared,
                       self.slot0 + r0), 0)  # fmt: skip

    def _again(self, kernel: Callable[..., None], r0: int, runs: list[RunInputs]) -> None:
        """Fly again, with all their turbulence, the runs from ``r0`` that reached the step
        past their first horizon (``turbulence.steps_within``): each alone, or, when that
        costs more (:data:`SINGLE_RUN_LANES` against the task's kernel's cost), the task's
        block (16- or 4-lane) again. Bit for bit the flights with all of it, as ``simulate``
        does; their progress slots start again from 0."""
        again = [j for j in range(len(runs)) if self.max_steps[r0 + j] < self.full_steps[r0 + j]
                 and self.summaries[r0 + j, L.Y_STEPS] >= self.max_steps[r0 + j]]  # fmt: skip
        if not again:
            return
        groups = [(j, j + 1) for j in again]
        if kernel is not fly and len(again) * SINGLE_RUN_LANES >= _cost(kernel):
            groups = [(0, len(runs))]
        noise: dict[tuple[int, int, int], tuple[int, Streams]] = {}
        for a, b in groups:
            sub = runs[a:b]
            turb = np.empty((b - a, max(r.turb_samples for r in sub), 3))
            for j, run in enumerate(sub):
                plan = run.turb_plan
                if plan is not None and (plan.seeds not in noise or noise[plan.seeds][0] < plan.n):
                    noise[plan.seeds] = (plan.n, draw_streams(plan.seeds, plan.n))
                fill_turbulence(plan, None if plan is None else noise[plan.seeds][1], turb[j])
            self._kernel(kernel if b - a > 1 else fly, r0 + a, sub, turb,
                         self.full_steps[r0 + a : r0 + b])  # fmt: skip


def simulate_batch(mission: MissionSpec, vehicles: Sequence[VehicleParams],
                   winds: Sequence[WindSpec], options: SimOptions | None = None, *,
                   initial_offsets: NDArray[np.float64] | None = None,
                   initial_socs: NDArray[np.float64] | None = None,
                   cruise_speeds: NDArray[np.float64] | None = None,
                   threads: int | None = None,
                   shared: NDArray[np.float64] | None = None,
                   shared_offset: int = 0, first_horizon: bool = False) -> BatchResult:  # fmt: skip
    """Fly ``mission`` once per (vehicle, wind, offset), in a few compiled calls.

    Run ``i`` is exactly ``simulate(mission, vehicles[i], winds[i], options,
    initial_offset=initial_offsets[i])``: each run derives its own gains and turbulence. Runs
    fly in blocks of 16 side by side (the derivatives vectorise across them, about three times
    the throughput of one run after another), those left over in 4-lane blocks or alone
    (:func:`work_plan`, whichever ends soonest on the threads); the calls go over ``threads``
    threads (None: one per core), and where the blocks keep every thread busy, the narrow calls
    on one more (:func:`engine.workplan.tail_beside`).

    Parameters
    ----------
    vehicles, winds : sequences of the same length R
        The runs' vehicles and winds.
    initial_offsets : ndarray, shape (R, 9), optional
        Initial-state offsets (:data:`OFFSET_COLUMNS`).
    initial_socs : ndarray, shape (R,), optional
        Per-run state of charge at take-off (0-1), instead of ``options.initial_soc``.
    cruise_speeds : ndarray, shape (R,), optional
        Per-run cruise speed (m/s) of a mission without per-waypoint speeds: run ``i`` is
        ``simulate(replace(mission, cruise_speed_m_s=cruise_speeds[i]), ...)``. The runs share
        the route built at 1 m/s, each with its speed as the kernel's speed factor.
    shared : ndarray(float64), shape (>= shared_offset + R + 1,), optional
        ``shared[0]`` set non-zero cancels every run; run ``i`` writes its simulated time (s)
        into ``shared[1 + shared_offset + i]`` as it flies.
    shared_offset : int
        Where this batch's runs start in ``shared`` (several batches of one job share one).
    first_horizon : bool
        Draw and filter each run's turbulence for its first horizon only
        (``engine.api.first_horizon_s``), not its whole time limit, as ``simulate`` does, and
        fly again with all of it the runs that outlive it (alone, or their block again): the
        same results, bit for bit. For batches whose runs rarely outlive it (a Monte-Carlo
        about one mission, ``engine.montecarlo``); in a batch of many runs that time out (a
        sweep into winds the vehicle cannot beat) the flights again would cost up to 1.6 x.

    Memory: the output is R x (longest flight x output rate) x 36 float64; at the 10 Hz
    default a long survey is about 7.6 MB per run, so large batches should ask for a lower
    ``options.output_rate_hz``.
    """
    options = options or SimOptions()
    n_runs = len(vehicles)
    if n_runs == 0 or len(winds) != n_runs:
        raise InvalidParameterError("winds", f"needs one wind per vehicle ({n_runs}), got "
                                    f"{len(winds)}")  # fmt: skip
    if initial_offsets is not None and np.shape(initial_offsets) != (n_runs, len(OFFSET_COLUMNS)):
        raise InvalidParameterError(
            "initial_offsets", f"needs shape ({n_runs}, {len(OFFSET_COLUMNS)})"
        )
    turb_dt = {w.turbulence_dt_s for w in winds}
    if len(turb_dt) != 1:
        raise InvalidParameterError("winds", "every run needs the same turbulence_dt_s")
    navs = {v.autopilot.navigation for v in vehicles}
    if len(navs) != 1 or (navs != {"lookahead"} and
                          len({v.autopilot for v in vehicles}) != 1):  # fmt: skip
        raise InvalidParameterError("vehicles", "every run flies the same route: the same "
                                    "autopilot.navigation (and, for a firmware model, the "
                                    "same autopilot limits)")  # fmt: skip
    missions = [mission] * n_runs
    scales = [1.0] * n_runs
    if cruise_speeds is not None:
        if navs != {"lookahead"}:
            raise InvalidParameterError("cruise_speeds", "a speed sweep scales one route; "
                                        "a firmware navigation model plans each speed")
        if np.shape(cruise_speeds) != (n_runs,) or mission.speeds_m_s is not None:
            raise InvalidParameterError("cruise_speeds", f"needs shape ({n_runs},), and a "
                                        "mission without per-waypoint speeds")  # fmt: skip
        missions = [replace(mission, cruise_speed_m_s=float(v)) for v in cruise_speeds]
        scales = [float(v) for v in cruise_speeds]
        mission = replace(mission, cruise_speed_m_s=1.0)  # the shared route, at 1 m/s
    route = flight_route(mission, vehicles[0])
    offsets = [None] * n_runs if initial_offsets is None else list(initial_offsets)
    socs = np.full(n_runs, options.initial_soc)
    if initial_socs is not None:
        if np.shape(initial_socs) != (n_runs,):
            raise InvalidParameterError("initial_socs", f"needs shape ({n_runs},)")
        socs = np.asarray(initial_socs, dtype=np.float64)
    per_run = [options if initial_socs is None else replace(options, initial_soc=float(x))
               for x in socs]  # fmt: skip (SimOptions validates each SOC)
    routes = [route] if cruise_speeds is None else [build_route(m) for m in missions]
    # Checked and sized here, before any task starts: each run's offset, time limit (the
    # nominal flight once per route and vertical limits) and turbulence length. The tasks
    # prepare the runs themselves (_Tasks.fly), in their threads.
    if initial_offsets is not None:
        offsets = [check_offset(off) for off in initial_offsets]
    nominal: dict[tuple[int, float, float], float] = {}
    runs: list[_Run] = []
    horizons: list[float] = []
    for i, (m, scale, v, w, o, off) in enumerate(
            zip(missions, scales, vehicles, winds, per_run, offsets, strict=True)):  # fmt: skip
        run_route = routes[min(i, len(routes) - 1)]
        key = (min(i, len(routes) - 1), v.autopilot.max_climb_m_s, v.autopilot.max_descent_m_s)
        if (first_horizon or not o.max_flight_time_s) and key not in nominal:
            nominal[key] = nominal_duration_s(run_route, v)
        t_max = time_limit_s(o, run_route, v, nominal.get(key))
        runs.append(_Run(m, run_route, v, w, o, off, scale, t_max))
        horizons.append(first_horizon_s(nominal[key], t_max) if first_horizon else t_max)
    needs = [noise_need(r.wind, h) for r, h in zip(runs, horizons, strict=True)]
    ctrl_every, out_every = step_periods(options)
    if shared is None:
        shared, shared_offset = np.zeros(n_runs + 1), 0
    if shared_offset < 0:
        raise InvalidParameterError("shared_offset", f"must be >= 0, got {shared_offset}")
    check_shared(shared, shared_offset + n_runs + 1)
    max_steps = np.array([math.ceil(r.t_max_s / r.options.dt_s) for r in runs], dtype=np.int64)
    first_steps = max_steps.copy()  # at most the steps within each run's first horizon
    for i, (r, need) in enumerate(zip(runs, needs, strict=True)):
        full = noise_need(r.wind, r.t_max_s)
        if need is not None and full is not None and need.n < full.n:
            first_steps[i] = min(max_steps[i], steps_within(need.n, r.wind.turbulence_dt_s,
                                                            r.options.dt_s))  # fmt: skip
    rows = int(max_steps.max()) // out_every + 2
    out = np.empty((n_runs, rows, L.NOUT))  # each task sets its runs' rows after the end to NaN
    summaries = np.zeros((n_runs, L.NY))
    n_threads = max(1, threads or os.cpu_count() or 1)
    tasks = work_plan(n_runs, n_threads)
    n_blocks = sum(kernel is fly_block for kernel, _ in tasks)  # first in the plan
    beside = tail_beside(n_blocks, len(tasks) - n_blocks, n_threads)
    pooled, tail = (tasks[:n_blocks], tasks[n_blocks:]) if beside else (tasks, [])
    workers = min(len(pooled), n_threads)
    flights = _Tasks(runs, needs, first_steps, flight_config(
        route, mission.lookahead_m, mission.waypoint_radius_m, winds[0].turbulence_dt_s,
        options.dt_s, ctrl_every, out_every), out, summaries, shared, 1 + shared_offset,
        workers + beside, full_steps=max_steps)  # fmt: skip
    flights.set_plan(tasks)
    # Runs write disjoint rows of the outputs; the kernels release the GIL, so threads fly
    # blocks and single runs at the same time, the blocks first (longest work first); where
    # the blocks keep every thread busy, the narrow calls on one more thread from the start
    # (engine.workplan.tail_beside).
    if workers + beside <= 1:
        for kernel, r0 in tasks:
            flights.fly(kernel, r0)
    else:
        with ThreadPoolExecutor(workers) as pool, ThreadPoolExecutor(1) as side:
            futures = [side.submit(flights.fly_all, tail)] if beside else []
            futures += [pool.submit(flights.fly, kernel, r0) for kernel, r0 in pooled]
            for done in futures:
                done.result()
    n_rows = summaries[:, L.Y_N_OUT].astype(np.int64)
    charge_ah = summaries[:, L.Y_CHARGE] / 3600.0
    capacity = np.array([v.battery_capacity_ah for v in vehicles])
    return BatchResult(
        status=summaries[:, L.Y_STATUS].astype(np.int64),
        reason_code=summaries[:, L.Y_REASON].astype(np.int64),
        flight_time_s=summaries[:, L.Y_T_END].copy(),
        energy_j=summaries[:, L.Y_ENERGY].copy(),
        final_soc_pct=100.0 * (socs - charge_ah / capacity),
        min_voltage_v=summaries[:, L.Y_VMIN].copy(),
        max_current_a=summaries[:, L.Y_IMAX].copy(),
        n_rows=n_rows,
        series=out,
        summaries=summaries,
        route=route,
        vehicles=tuple(vehicles),
        options=options,
        initial_socs=None if initial_socs is None else socs.copy(),
    )
