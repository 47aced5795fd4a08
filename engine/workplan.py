"""How a batch's runs are split into kernel calls: the cost model of ``engine.batch.work_plan``.

The kernel flies 1 (``fly``), 4 (``fly_quad``) or 16 (``fly_block``) runs side by side; a
call costs what its lanes cost, padded lanes too. The costs below are measurements, in lanes
of a 16-lane block; a plan is scored by when its last task ends on the given threads.
"""

from __future__ import annotations

from engine.core.loop import LANES, QUAD_LANES

__all__ = ["PLAN_TOLERANCE", "QUAD_CALL_LANES", "SINGLE_RUN_LANES", "plan_counts", "tail_beside"]


#: Cost of one run flown alone, in lanes of a block, measured on the long survey
#: (2026-12-18, docs/benchmarks.md Session 14): a single flight 0.69 s at dt = 1 ms and
#: 0.088-0.094 s at the fast step (bench_engine.py), a lane of a full block 0.19 s and
#: 0.027 s in CPU time (ab_inproc.py --mc 16 --dt 0.001: 3.11 s per 16 runs; --mc 32 --dt
#: 0.01: 0.87 s per 32): 3.3-3.6 lanes, so 3.5 (it was 2.5 when the block kernel was slower).
#: ``bench_widths.py`` (docs/performance.md §5d, 2026-12-18) gave 3.4-3.7.
SINGLE_RUN_LANES = 3.5
#: Cost of one call of the 4-lane kernel (``fly_quad``), padded lanes included, in lanes of a
#: block: measured 2026-12-18 with ``tests/benchmarks/bench_widths.py`` (CPU time per
#: lane-step, one thread, the widths alternately in one process; docs/performance.md §5d):
#: a 4-lane lane 1.51 x a 16-lane one at dt = 1 ms, 1.42 x at the fast step: 5.7-6.0, so 6.
QUAD_CALL_LANES = 6.0


def _makespan(costs: list[float], threads: int) -> float:
    """The end of the last of ``costs`` (longest first) taken by ``threads`` threads, each
    taking the next task when it is free: a thread pool's queue in that order."""
    free = [0.0] * max(1, threads)
    for cost in costs:
        i = free.index(min(free))
        free[i] += cost
    return max(free)


def tail_beside(blocks: int, narrow: int, threads: int) -> bool:
    """Whether a plan's ``narrow`` calls (4-lane and single runs) fly on a thread of their own,
    beside the ``threads`` threads of its 16-lane blocks and from the start, rather than after
    the blocks: where the blocks keep every thread busy, the tail would otherwise run last on
    one thread while the others wait. 100 runs on 2 threads: three blocks on each thread and
    the 4-lane call after them, 54 lanes' time; beside them, the cores shared, 51
    (:func:`_plan_makespan`; measured 9.05-9.51 s against 9.46-9.50 s at dt = 1 ms,
    docs/performance.md §2i)."""
    return threads > 1 and blocks >= threads and narrow > 0


def _plan_makespan(blocks: int, narrow: list[float], threads: int) -> float:
    """When the last task of a plan ends: ``blocks`` 16-lane blocks and the ``narrow`` calls'
    costs on ``threads`` threads (:func:`_makespan`), or, where :func:`tail_beside`, the blocks
    on the threads and the narrow calls (cost T in all) on one more thread. The kernel's cores
    are then shared by ``threads + 1`` threads until the tail ends, at T (n + 1) / n on n
    threads, each block thread T further: the blocks end T / n later than alone (an estimate:
    the operating system's fair share; at least the tail alone and the work over n threads)."""
    if not tail_beside(blocks, len(narrow), threads):
        return _makespan([float(LANES)] * blocks + narrow, threads)
    tail = sum(narrow)
    per_thread = _makespan([float(LANES)] * blocks, threads)
    return max(per_thread + tail / threads, tail, (LANES * blocks + tail) / threads)


#: Plans whose last task ends within this fraction of the soonest count as equally fast (the
#: costs above are measurements good to a few per cent): of them, the least work is chosen.
#: So 17 runs on 2 threads fly as a block and a single run (16 lanes' time, 19.5 of work),
#: not as four 4-lane calls and a single run (15.5 and 27.5).
PLAN_TOLERANCE = 0.05


def _plans(n_runs: int, threads: int, quad: bool) -> list[tuple[int, int, int]]:
    """The (blocks, 4-lane calls, single runs) that fly ``n_runs`` runs, none with a call that
    holds no run (padded: the last block or 4-lane call only, and then no call after it).
    From ``threads + 1`` blocks fewer than the full ones, up to ``4 threads + 4`` 4-lane
    calls and as many single runs: more cannot shorten the tail of the plan. Not ``quad``: no
    4-lane call."""
    limit = 4 * threads + 4
    plans = []
    for b in range(max(0, n_runs // LANES - threads - 1), -(-n_runs // LANES) + 1):
        rest = n_runs - b * LANES
        if rest <= 0:
            plans.append((b, 0, 0))  # the last block padded (or full)
            continue
        for q in range(min(-(-rest // QUAD_LANES), limit) + 1 if quad else 1):
            s = max(0, rest - q * QUAD_LANES)  # 0: the last 4-lane call padded (or full)
            if s <= limit:
                plans.append((b, q, s))
    return plans


def plan_counts(n_runs: int, threads: int = 1, quad: bool = True) -> tuple[int, int, int]:
    """(16-lane blocks, 4-lane calls, single runs) to fly ``n_runs`` runs on ``threads``
    threads (``engine.batch.work_plan`` makes them kernel calls); no 4-lane call unless
    ``quad``.

    Of the plans of :func:`_plans`, those whose last task ends within
    :data:`PLAN_TOLERANCE` of the soonest (:func:`_plan_makespan` with the measured costs
    :data:`SINGLE_RUN_LANES`, :data:`QUAD_CALL_LANES`, the tasks taken longest first), then
    of them the one with the least work, then the fewest calls.
    """
    threads = max(1, threads)
    scored = []
    for b, q, s in _plans(n_runs, threads, quad):
        narrow = [QUAD_CALL_LANES] * q + [SINGLE_RUN_LANES] * s
        scored.append((_plan_makespan(b, narrow, threads), LANES * b + sum(narrow), b + q + s,
                       (b, q, s)))  # fmt: skip
    soonest = min(x[0] for x in scored)
    _, _, counts = min(x[1:] for x in scored if x[0] <= soonest * (1.0 + PLAN_TOLERANCE))
    return counts
