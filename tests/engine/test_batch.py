"""Many runs in one call (``simulate_batch``), initial offsets, progress and cancel."""

from __future__ import annotations

import threading
import time
from dataclasses import replace

import numpy as np
import pytest

from engine.api import OFFSET_COLUMNS, SimOptions, WindSpec, simulate
from engine.batch import simulate_batch
from engine.core.loop import LANES
from engine.core.wind import body_to_ned, dryden_filters, dryden_ned, dryden_scales, dryden_series
from engine.errors import InvalidParameterError
from engine.presets import M690A
from engine.reference import LONG_SURVEY, SHORT_TRIANGLE
from engine.turbulence import NoiseBank, draw_noise, turbulence_plan

FAST = SimOptions(dt_s=0.01)


def _runs() -> tuple[list, list, np.ndarray]:
    vehicles = [M690A, M690A.with_changes(mass_kg=M690A.mass_kg * 1.08), M690A]
    winds = [SHORT_TRIANGLE.wind, WindSpec(speed_m_s=6.0, from_azimuth_rad=1.0, turbulence=True),
             WindSpec()]  # fmt: skip
    offsets = np.zeros((3, len(OFFSET_COLUMNS)))
    offsets[2] = [1.0, -0.5, -0.3, 0.2, -0.1, 0.0, 0.02, -0.01, 0.3]
    return vehicles, winds, offsets


def test_each_batch_run_is_the_run_flown_alone() -> None:
    vehicles, winds, offsets = _runs()
    batch = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST, initial_offsets=offsets)
    assert len(batch) == 3
    for i in range(3):
        alone = simulate(SHORT_TRIANGLE.mission, vehicles[i], winds[i], FAST,
                         initial_offset=offsets[i])  # fmt: skip
        run = batch.result(i)
        assert run.outcome == alone.outcome == "completed"
        assert run.energy_j == alone.energy_j  # bit for bit: same kernel, same inputs
        np.testing.assert_array_equal(run.series, alone.series)
        assert batch.energy_j[i] == alone.energy_j
        assert batch.final_soc_pct[i] == pytest.approx(alone.final_soc_pct, abs=1e-12)
        assert np.isnan(batch.series[i, batch.n_rows[i] :]).all()
    # The runs differ: heavier vehicle and stronger wind cost more.
    assert batch.energy_j[1] > batch.energy_j[0]


def _assert_each_run_equals_it_flown_alone(batch, vehicles, winds, offsets) -> None:
    """Each run of ``batch`` (the short triangle at the fast step) equals the same run flown
    alone: energy and every series sample, bit for bit."""
    for i in range(len(vehicles)):
        alone = simulate(SHORT_TRIANGLE.mission, vehicles[i], winds[i], FAST,
                         initial_offset=offsets[i])  # fmt: skip
        assert batch.energy_j[i] == alone.energy_j, i
        np.testing.assert_array_equal(batch.result(i).series, alone.series)


def test_runs_flown_in_vectorised_blocks_equal_the_runs_alone() -> None:
    """From 16 runs on, runs fly 16 lanes side by side; a partial last block is padded."""
    rng = np.random.default_rng(7)
    n = LANES + 3
    vehicles = [M690A.with_changes(mass_kg=M690A.mass_kg * (1.0 + 0.05 * rng.standard_normal()))
                for _ in range(n)]  # fmt: skip
    winds = [WindSpec(speed_m_s=abs(4.5 + rng.standard_normal()),
                      from_azimuth_rad=3.8 + 0.2 * rng.standard_normal(), turbulence=True)
             for _ in range(n)]  # fmt: skip
    offsets = 0.05 * rng.standard_normal((n, len(OFFSET_COLUMNS)))
    batch = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST, initial_offsets=offsets)
    assert batch.outcomes == ["completed"] * n
    _assert_each_run_equals_it_flown_alone(batch, vehicles, winds, offsets)
    assert len(set(batch.energy_j.tolist())) == n  # every lane flew its own run


def test_runs_flown_in_4_lane_calls_equal_the_runs_alone() -> None:
    """7 runs on one thread fly as two 4-lane calls (``fly_quad``), the second with a padded
    lane: each run bit for bit the run flown alone, the padded lane writes nothing (its run's
    progress slot is that of the 7th run, the slot after it untouched)."""
    from engine.batch import work_plan
    from engine.core.loop import QUAD_LANES, fly_quad

    n = 2 * QUAD_LANES - 1
    assert work_plan(n, 1) == [(fly_quad, 0), (fly_quad, QUAD_LANES)]
    rng = np.random.default_rng(11)
    vehicles = [M690A.with_changes(mass_kg=M690A.mass_kg * (1.0 + 0.05 * rng.standard_normal()))
                for _ in range(n)]  # fmt: skip
    winds = [WindSpec(speed_m_s=abs(4.0 + rng.standard_normal()), turbulence=i != 2,
                      from_azimuth_rad=rng.uniform(0.0, 6.0)) for i in range(n)]  # fmt: skip
    offsets = 0.05 * rng.standard_normal((n, len(OFFSET_COLUMNS)))
    shared = np.full(n + 2, -7.0)
    shared[0] = 0.0
    batch = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST, initial_offsets=offsets,
                           threads=1, shared=shared)  # fmt: skip
    assert batch.outcomes == ["completed"] * n
    _assert_each_run_equals_it_flown_alone(batch, vehicles, winds, offsets)
    assert len(set(batch.energy_j.tolist())) == n
    np.testing.assert_array_equal(shared[1 : n + 1], batch.flight_time_s)
    assert shared[n + 1] == -7.0


def test_thread_count_does_not_change_the_numbers() -> None:
    vehicles, winds, offsets = _runs()
    one = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST, initial_offsets=offsets,
                         threads=1)  # fmt: skip
    two = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST, initial_offsets=offsets,
                         threads=2)  # fmt: skip
    np.testing.assert_array_equal(one.summaries, two.summaries)


def test_the_tail_beside_the_blocks_gives_the_same_numbers() -> None:
    """36 runs on 2 threads: two blocks, one on each thread, and the 4-lane call on a third
    thread beside them from the start (engine.workplan.tail_beside); the numbers of one
    thread, which flies the calls one after another."""
    from engine.batch import work_plan
    from engine.core.loop import fly_block
    from engine.workplan import _plan_makespan, tail_beside

    n = 36
    plan = work_plan(n, 2)
    n_blocks = sum(k is fly_block for k, _ in plan)
    assert (n_blocks, len(plan)) == (2, 3) and tail_beside(n_blocks, 1, 2)
    assert not tail_beside(n_blocks, 1, 1) and not tail_beside(1, 1, 2)
    assert _plan_makespan(6, [6.0], 2) == 51.0  # 100 runs: 48 lanes a thread, then 6 / 2
    assert _plan_makespan(6, [6.0], 1) == 102.0  # one thread: one after another
    rng = np.random.default_rng(3)
    winds = [WindSpec(speed_m_s=rng.uniform(2.0, 7.0), from_azimuth_rad=rng.uniform(0, 6),
                      turbulence=True, seeds=(i + 1, i + 2, i + 3)) for i in range(n)]  # fmt: skip
    offsets = 0.05 * rng.standard_normal((n, len(OFFSET_COLUMNS)))
    one, two = (simulate_batch(SHORT_TRIANGLE.mission, [M690A] * n, winds, FAST,
                               initial_offsets=offsets, threads=t) for t in (1, 2))  # fmt: skip
    assert two.outcomes == ["completed"] * n
    np.testing.assert_array_equal(one.summaries, two.summaries)
    np.testing.assert_array_equal(one.series, two.series)


def test_initial_offset_moves_the_start() -> None:
    offset = np.zeros(len(OFFSET_COLUMNS))
    offset[:3] = [3.0, -2.0, -0.5]
    offset[3] = 1.0  # 1 m/s north
    offset[8] = 0.5  # yaw
    base = simulate(SHORT_TRIANGLE.mission, M690A, None, FAST)
    moved = simulate(SHORT_TRIANGLE.mission, M690A, None, FAST, initial_offset=offset)
    np.testing.assert_allclose(moved.column("x_m")[0] - base.column("x_m")[0], 3.0)
    np.testing.assert_allclose(moved.column("y_m")[0] - base.column("y_m")[0], -2.0)
    np.testing.assert_allclose(moved.column("vn_m_s")[0], 1.0, atol=1e-12)
    np.testing.assert_allclose(moved.column("ve_m_s")[0], 0.0, atol=1e-12)
    with pytest.raises(InvalidParameterError, match="initial_offset"):
        simulate(SHORT_TRIANGLE.mission, M690A, None, FAST, initial_offset=np.zeros(3))


def test_progress_is_written_and_cancel_stops_every_run() -> None:
    shared = np.zeros(2)
    done = simulate(SHORT_TRIANGLE.mission, M690A, None, FAST, shared=shared)
    assert shared[1] == done.flight_time_s

    shared = np.zeros(3)
    shared[0] = 1.0  # cancelled before the start
    batch = simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 2, [WindSpec()] * 2, FAST,
                           shared=shared)  # fmt: skip
    assert batch.outcomes == ["cancelled", "cancelled"]
    assert (batch.flight_time_s == 0.0).all()


def test_cancel_from_another_thread_stops_a_running_flight() -> None:
    """The kernel releases the GIL: another thread sees progress and can stop it."""
    shared = np.zeros(2)
    out: list = []

    def fly() -> None:
        out.append(simulate(LONG_SURVEY.mission, M690A, None, SimOptions(), shared=shared))

    worker = threading.Thread(target=fly)
    worker.start()
    deadline = time.monotonic() + 60.0
    while shared[1] < 5.0 and time.monotonic() < deadline:
        time.sleep(0.005)
    seen = shared[1]
    shared[0] = 1.0
    worker.join(60.0)
    result = out[0]
    assert seen >= 5.0
    assert result.outcome == "cancelled"
    assert seen <= result.flight_time_s < 1000.0  # the full flight is about 1160 s


def test_batch_input_errors_name_the_field() -> None:
    with pytest.raises(InvalidParameterError, match="winds"):
        simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 2, [WindSpec()], FAST)
    with pytest.raises(InvalidParameterError, match="initial_offsets"):
        simulate_batch(SHORT_TRIANGLE.mission, [M690A], [WindSpec()], FAST,
                       initial_offsets=np.zeros((2, 9)))  # fmt: skip
    with pytest.raises(InvalidParameterError, match="shared"):
        simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 2, [WindSpec()] * 2, FAST,
                       shared=np.zeros(2))  # fmt: skip


def test_a_bad_run_late_in_a_batch_raises_before_any_run_flies() -> None:
    """The tasks prepare their own runs in their threads: every run's inputs are still checked
    before the first kernel starts (a bad offset at run 90 of 100: no run wrote progress)."""
    offsets = np.zeros((100, len(OFFSET_COLUMNS)))
    offsets[90, 3] = np.nan
    shared = np.zeros(101)
    with pytest.raises(InvalidParameterError, match="initial_offset"):
        simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 100, [WindSpec()] * 100, FAST,
                       initial_offsets=offsets, shared=shared, threads=2)  # fmt: skip
    assert not shared.any()


def test_runs_of_other_vertical_limits_get_their_own_time_limit() -> None:
    """The nominal flight (the time limit's base) is computed once per route and vertical
    limits: a slow-climbing run after a normal one keeps its own, longer limit, and completes
    as it does alone (with the normal run's limit it would run out of time)."""
    slow = M690A.with_changes(autopilot=replace(M690A.autopilot, max_climb_m_s=0.1,
                                                max_descent_m_s=0.1))  # fmt: skip
    vehicles, winds = [M690A, slow], [WindSpec(), WindSpec()]
    batch = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST)
    for i in range(2):
        alone = simulate(SHORT_TRIANGLE.mission, vehicles[i], winds[i], FAST)
        assert batch.outcomes[i] == alone.outcome == "completed"
        assert batch.energy_j[i] == alone.energy_j
    assert batch.flight_time_s[1] > 2.0 * batch.flight_time_s[0] + 120.0


def test_shared_offset_places_the_runs_progress() -> None:
    """Several batches of one job share one block: batch k's runs start at slot 1 + offset."""
    shared = np.zeros(1 + 2 + 3)
    batch = simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 3, [WindSpec()] * 3, FAST,
                           shared=shared, shared_offset=2)  # fmt: skip
    assert shared[1] == shared[2] == 0.0
    np.testing.assert_array_equal(shared[3:], batch.flight_time_s)
    with pytest.raises(InvalidParameterError, match="shared"):
        simulate_batch(SHORT_TRIANGLE.mission, [M690A] * 3, [WindSpec()] * 3, FAST,
                       shared=np.zeros(5), shared_offset=2)  # fmt: skip


def test_work_plan_blocks_quads_and_leftovers() -> None:
    """The plan that ends soonest on the threads (engine.workplan's measured costs: a single
    run 3.5 lanes of a block, a 4-lane call 6), of those the least work."""
    from engine.batch import task_runs, work_plan
    from engine.core.loop import QUAD_LANES, fly, fly_block, fly_quad

    names = {fly: "single", fly_quad: "quad", fly_block: "block"}

    def shape(n: int, threads: int = 1) -> list[tuple[str, int]]:
        return [(names[k], r0) for k, r0 in work_plan(n, threads)]

    blocks = [("block", r) for r in range(0, 96, LANES)]
    assert shape(100, 2) == shape(100, 1) == [*blocks, ("quad", 96)]  # was 4 singles: 55 vs 54
    assert shape(1) == [("single", 0)] and shape(2, 2) == [("single", 0), ("single", 1)]
    assert shape(3) == shape(4) == [("quad", 0)]  # 6 lanes' time against 10.5 and 14 alone
    assert shape(8) == shape(8, 2) == [("quad", 0), ("quad", 4)]  # 12 or 6, against 16
    assert shape(10) == [("block", 0)]  # 16, against 18 for three 4-lane calls
    assert shape(10, 2) == [("quad", 0), ("quad", 4), ("single", 8), ("single", 9)]  # 9.5
    assert shape(LANES) == [("block", 0)]
    assert shape(LANES, 2) == [("quad", r) for r in range(0, LANES, QUAD_LANES)]  # 12 vs 16
    assert shape(17, 2) == [("block", 0), ("single", 16)]  # 15.5 for quads: within 5 %
    assert shape(20) == shape(20, 2) == [("block", 0), ("quad", 16)]
    assert shape(33) == shape(33, 2) == [("block", 0), ("block", 16), ("single", 32)]
    for n in (1, 3, 5, 7, 13, 15, 16, 17, 21, 37, 64, 100, 250):
        for threads in (1, 2, 3, 8):  # every run in exactly one call, no call without a run
            plan = work_plan(n, threads)
            covered = [r for k, r0 in plan for r in range(*task_runs(k, r0, n))]
            assert covered == list(range(n)), (n, threads, plan)
            costs = [{fly: 3.5, fly_quad: 6.0, fly_block: 16.0}[k] for k, _ in plan]
            assert costs == sorted(costs, reverse=True)  # the costliest first


def test_work_plan_without_4_lane_calls() -> None:
    """With ``use_quad(False)`` (the service's workers, app.worker.warm_up) no plan flies a
    4-lane call: blocks and single runs as before the 4-lane kernel, every run once."""
    from engine import use_quad
    from engine.batch import task_runs, work_plan
    from engine.core.loop import fly, fly_block

    before = use_quad(False)
    try:
        assert before is True  # on by default
        assert work_plan(100, 2) == [(fly_block, r) for r in range(0, 96, LANES)] + [
            (fly, r) for r in range(96, 100)]  # fmt: skip
        assert work_plan(10) == [(fly_block, 0)] and work_plan(3) == [(fly, r) for r in range(3)]
        for n in (1, 3, 8, 10, 17, 20, 100):
            for threads in (1, 2):
                plan = work_plan(n, threads)
                assert {k for k, _ in plan} <= {fly, fly_block}, (n, threads, plan)
                covered = [r for k, r0 in plan for r in range(*task_runs(k, r0, n))]
                assert covered == list(range(n))
    finally:
        use_quad(before)


@pytest.mark.parametrize("n", [LANES + 3, 10])  # a block, a padded 4-lane call; 4-lane, alone
def test_each_run_of_blocks_over_threads_is_the_run_alone_whatever_its_turbulence(n: int) -> None:
    """Each task fills its runs' turbulence where it flies them (engine.batch._Tasks): runs
    with their own seeds, shared seeds, no turbulence, no wind, and a longer time limit (more
    turbulence samples than the others: the rest of the buffer padded) in one block, on two
    threads, are each the run flown alone, series and all."""
    from dataclasses import replace

    rng = np.random.default_rng(5)
    slow = M690A.with_changes(autopilot=replace(M690A.autopilot, max_climb_m_s=1.0))
    vehicles = [slow if i in (4, n - 2) else M690A for i in range(n)]
    winds = [WindSpec(speed_m_s=3.0 + rng.uniform(0.0, 4.0), from_azimuth_rad=rng.uniform(0, 6),
                      turbulence=True, seeds=(7 + 3 * (i % 5), 8 + 3 * (i % 5), 9 + 3 * (i % 5)))
             for i in range(n)]  # fmt: skip
    winds[2] = WindSpec(speed_m_s=5.0)  # no turbulence, inside the block
    winds[n - 3] = WindSpec()  # no wind
    offsets = 0.05 * rng.standard_normal((n, len(OFFSET_COLUMNS)))
    batch = simulate_batch(SHORT_TRIANGLE.mission, vehicles, winds, FAST,
                           initial_offsets=offsets, threads=2)  # fmt: skip
    assert batch.outcomes == ["completed"] * n
    _assert_each_run_equals_it_flown_alone(batch, vehicles, winds, offsets)
    assert len(set(batch.energy_j.tolist())) == n


def test_dryden_ned_equals_the_filter_then_the_rotation() -> None:
    """The one-pass kernel that fills the batch's turbulence is bit for bit the two it
    replaced (``dryden_series`` then ``body_to_ned``), also written into a view."""
    rng = np.random.default_rng(11)
    for altitude, speed, airspeed, dt in ((30.0, 7.0, 12.0, 0.02), (2.0, 1.0, 1.0, 0.001),
                                          (120.0, 15.0, 25.0, 0.5)):  # fmt: skip
        ad, ld, c, l0 = dryden_filters(*dryden_scales(altitude, speed), airspeed, dt)
        n = 5000
        noise = rng.standard_normal((3, n + 1, 2))
        chi = rng.uniform(0.0, 2.0 * np.pi)
        body, want = np.empty((n, 3)), np.empty((n, 3))
        dryden_series(ad, ld, c, l0, noise, body)
        body_to_ned(body, np.cos(chi), np.sin(chi), want)
        big = np.full((3, n + 7, 3), np.nan)
        dryden_ned(ad, ld, c, l0, noise, np.cos(chi), np.sin(chi), big[1, :n])
        np.testing.assert_array_equal(big[1, :n], want)
        assert np.isnan(big[1, n:]).all() and np.isnan(big[0]).all() and np.isnan(big[2]).all()


def test_noise_bank_draws_each_seed_triple_once_as_long_as_its_longest_run() -> None:
    def plan(seeds: tuple[int, int, int], duration_s: float):
        wind = WindSpec(speed_m_s=5.0, turbulence=True, seeds=seeds)
        return turbulence_plan(wind, SHORT_TRIANGLE.mission, np.full((2, 8), -30.0), duration_s)

    short, long, other = plan((1, 2, 3), 10.0), plan((1, 2, 3), 30.0), plan((4, 5, 6), 10.0)
    bank = NoiseBank([short, None, long, other])
    first = bank.take(short)
    assert bank.take(None) is None
    assert first.shape == (3, long.n + 1, 2)
    np.testing.assert_array_equal(first, draw_noise((1, 2, 3), long.n))
    # A shorter draw is the start of a longer one: the short run reads what it drew alone.
    np.testing.assert_array_equal(first[:, : short.n + 1], draw_noise((1, 2, 3), short.n))
    assert bank.take(long) is first  # drawn once
    np.testing.assert_array_equal(bank.take(other), draw_noise((4, 5, 6), other.n))


def test_noise_bank_gives_a_waiting_thread_work_while_another_draws() -> None:
    """``take(plan, while_waiting)`` draws the streams nobody else is drawing, calls
    ``while_waiting`` while another thread holds one (the test holds stream 1's lock), then
    waits for it: the same noise as :func:`draw_noise`; uncontended, no call."""
    wind = WindSpec(speed_m_s=5.0, turbulence=True, seeds=(7, 8, 9))
    plan = turbulence_plan(wind, SHORT_TRIANGLE.mission, np.full((2, 8), -30.0), 10.0)
    bank = NoiseBank([plan, plan])
    got: list[np.ndarray] = []
    waiting = threading.Event()
    lock = bank._locks[plan.seeds][1]
    lock.acquire()
    worker = threading.Thread(target=lambda: got.append(bank.take(plan, waiting.set)))
    worker.start()
    assert waiting.wait(10.0)
    assert not got  # still waiting for stream 1
    lock.release()
    worker.join(10.0)
    np.testing.assert_array_equal(got[0], draw_noise((7, 8, 9), plan.n))
    calls: list[int] = []
    assert bank.take(plan, lambda: calls.append(0)) is got[0]
    assert calls == []
