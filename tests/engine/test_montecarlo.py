"""Monte-Carlo draws, runs, replay and scenario presets (engine.montecarlo, engine.scenarios)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.api import OFFSET_COLUMNS, SimOptions, WindSpec, simulate
from engine.errors import InvalidParameterError
from engine.montecarlo import (
    DISTURBANCE_NAMES,
    Disturbances,
    MonteCarloSpec,
    Normal,
    band_grid,
    draw_runs,
    run_inputs,
    run_monte_carlo,
)
from engine.presets import M690A
from engine.reference import SHORT_TRIANGLE
from engine.scenarios import PAPER_DISTURBANCES, SCENARIOS

FAST = SimOptions(dt_s=0.01)
WIND = WindSpec(speed_m_s=4.0, from_azimuth_rad=1.0, turbulence=True)
REQUEST = Disturbances(
    mass_kg=Normal(0.2, 0.15),
    izz_kg_m2=Normal(0.0, 0.01),
    north_m=Normal(-1.0, 0.5),
    yaw_rad=Normal(0.0, 0.1),
    wind_speed_m_s=Normal(0.5, 1.0),
    wind_from_azimuth_rad=Normal(0.0, math.radians(15.0)),
    battery_capacity_ah=Normal(-0.5, 0.6),
    battery_resistance_ohm=Normal(0.0, 0.002),
    avionics_power_w=Normal(2.0, 3.0),
    thrust_coefficient=Normal(0.0, 1e-4),
    torque_coefficient=Normal(0.0, 1e-5),
)


def _nominal(name: str) -> float:
    if name in OFFSET_COLUMNS:
        return 0.0
    if name.startswith("wind_"):
        return WIND.speed_m_s if name == "wind_speed_m_s" else WIND.from_azimuth_rad
    return float(getattr(M690A, name))


def test_drawn_sample_means_and_stds_match_the_request() -> None:
    n = 20_000
    table = draw_runs(MonteCarloSpec(runs=n, seed=7, disturbances=REQUEST), M690A, WIND)
    assert table.values.shape == (n, len(DISTURBANCE_NAMES))
    for name in DISTURBANCE_NAMES:
        normal = getattr(REQUEST, name)
        x = table.column(name) - _nominal(name)
        if normal.std == 0.0:  # undisturbed: the nominal value itself, bit for bit
            assert (table.column(name) == _nominal(name) + normal.mean).all(), name
            continue
        # 5 standard errors: a false alarm about once in 1.7 million per figure.
        assert abs(x.mean() - normal.mean) < 5.0 * normal.std / math.sqrt(n), name
        assert abs(x.std(ddof=1) - normal.std) < 5.0 * normal.std / math.sqrt(2.0 * (n - 1)), name
    # The columns are independent draws: no correlation beyond sampling noise.
    corr = np.corrcoef(table.column("mass_kg"), table.column("wind_speed_m_s"))[0, 1]
    assert abs(corr) < 5.0 / math.sqrt(n)


def test_draws_are_seeded_mersenne_twister_and_prefix_stable() -> None:
    spec = MonteCarloSpec(runs=50, disturbances=REQUEST)
    a, b = draw_runs(spec, M690A, WIND), draw_runs(spec, M690A, WIND)
    np.testing.assert_array_equal(a.values, b.values)
    z = np.random.RandomState(0).standard_normal((50, len(DISTURBANCE_NAMES)))
    np.testing.assert_array_equal(a.column("mass_kg"), M690A.mass_kg + (0.2 + 0.15 * z[:, 0]))
    other = draw_runs(MonteCarloSpec(runs=50, seed=1, disturbances=REQUEST), M690A, WIND)
    assert not np.allclose(a.values, other.values)
    # Run k draws the same in a request of any size.
    np.testing.assert_array_equal(draw_runs(spec, M690A, WIND, runs=10).values, a.values[:10])


def test_zero_disturbance_gives_identical_runs_equal_to_the_nominal_flight() -> None:
    spec = MonteCarloSpec(runs=3)
    mc = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST, spec)
    nominal = simulate(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST)
    assert mc.outcomes == ["completed"] * 3
    assert (mc.result("energy_j") == nominal.energy_j).all()
    assert (mc.result("flight_time_s") == nominal.flight_time_s).all()
    assert (mc.result("min_voltage_v") == nominal.min_voltage_v).all()
    np.testing.assert_array_equal(mc.soc_pct[0], mc.soc_pct[2])


def test_replay_of_run_k_equals_run_k_of_the_batch() -> None:
    spec = MonteCarloSpec(runs=4, seed=3, disturbances=PAPER_DISTURBANCES,
                          vary_turbulence_seeds=True)  # fmt: skip
    mc = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST, spec)
    assert len(set(mc.result("energy_j").tolist())) == 4  # the runs differ
    for k in range(4):
        vehicle, wind, offset = mc.table.inputs(k)
        alone = simulate(SHORT_TRIANGLE.mission, vehicle, wind, FAST, initial_offset=offset)
        assert alone.energy_j == mc.result("energy_j")[k]
        assert alone.flight_time_s == mc.result("flight_time_s")[k]
        assert alone.min_voltage_v == mc.result("min_voltage_v")[k]
        assert alone.final_soc_pct == pytest.approx(mc.result("final_soc_pct")[k], abs=1e-12)
    # A chunk flown on its own (as a worker does) gives the same runs.
    part = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST, spec,
                           start=2, stop=4)  # fmt: skip
    np.testing.assert_array_equal(part.results, mc.results[2:4])
    np.testing.assert_array_equal(part.run_index, [2, 3])
    np.testing.assert_array_equal(part.voltage_v, mc.voltage_v[2:4])


def test_soc_band_samples_follow_the_flown_series() -> None:
    mc = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST,
                         MonteCarloSpec(runs=1))  # fmt: skip
    nominal = simulate(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind,
                       SimOptions(dt_s=0.01, output_rate_hz=100.0))  # fmt: skip
    t, grid = nominal.column("time_s"), mc.band_time_s
    inside = grid <= t[-1]
    expected = np.interp(grid[inside], t, nominal.column("soc_pct"))
    np.testing.assert_allclose(mc.soc_pct[0, inside], expected, rtol=1e-6)
    assert np.isnan(mc.soc_pct[0, ~inside]).all()
    assert mc.soc_pct[0, 0] == pytest.approx(100.0)


def test_negative_wind_draw_flies_the_same_wind_vector() -> None:
    row = np.array([_nominal(n) for n in DISTURBANCE_NAMES])
    row[DISTURBANCE_NAMES.index("wind_speed_m_s")] = -2.0
    row[DISTURBANCE_NAMES.index("wind_from_azimuth_rad")] = 0.25
    _, wind, _ = run_inputs(M690A, WIND, row, 100)
    assert wind.speed_m_s == 2.0
    assert wind.from_azimuth_rad == pytest.approx(0.25 + math.pi)
    assert wind.seeds == (100, 101, 102)
    np.testing.assert_allclose(wind.mean_ned_m_s(), [2.0 * math.cos(0.25), 2.0 * math.sin(0.25), 0])


def test_bad_disturbances_name_the_parameter() -> None:
    with pytest.raises(InvalidParameterError) as err:
        Disturbances.from_dict({"mass_kg": {"mean": 0.0, "std": -1.0}})
    assert err.value.field == "disturbances.mass_kg.std"
    with pytest.raises(InvalidParameterError) as err:
        Disturbances.from_dict({"colour": {"std": 1.0}})
    assert err.value.field == "disturbances.colour"
    wild = Disturbances(battery_resistance_ohm=Normal(std=1.0))
    huge = MonteCarloSpec(runs=20, disturbances=wild)
    with pytest.raises(InvalidParameterError) as err:
        run_monte_carlo(SHORT_TRIANGLE.mission, M690A, WIND, FAST, huge)
    assert err.value.field == "disturbances.battery_resistance_ohm"
    with pytest.raises(InvalidParameterError, match="runs"):
        MonteCarloSpec(runs=0)
    assert Disturbances.from_dict(REQUEST.to_dict()) == REQUEST


def test_band_grid_steps_are_round_and_cover_the_time_limit() -> None:
    for options in (FAST, SimOptions(dt_s=0.001, max_flight_time_s=5000.0)):
        grid = band_grid(SHORT_TRIANGLE.mission, M690A, options)
        step = grid[1] - grid[0]
        mantissa = step / 10.0 ** math.floor(math.log10(step))
        assert round(mantissa, 9) in (1.0, 2.0, 5.0)
        assert grid.shape[0] <= 500
        limit = options.max_flight_time_s or grid[-1]
        assert grid[-1] <= limit < grid[-1] + step


def test_every_scenario_is_valid_and_headwind_costs_more_than_tailwind() -> None:
    assert {"long-survey-all", "long-survey-wind", "long-survey-mass", "short-triangle-all",
            "short-triangle-wind", "short-triangle-mass", "straight-200m-headwind-4.5",
            "straight-200m-tailwind-9"} <= set(SCENARIOS)  # fmt: skip
    for scenario in SCENARIOS.values():
        table = draw_runs(scenario.spec(), M690A, scenario.wind)
        for k in range(len(table)):
            table.inputs(k)  # every drawn run is a valid vehicle and wind
    energy = {}
    for name in ("straight-200m-headwind-9", "straight-200m-tailwind-9"):
        s = SCENARIOS[name]
        flight = simulate(s.mission, M690A, s.wind, FAST)
        assert flight.outcome == "completed"
        energy[name] = flight.energy_j
    assert energy["straight-200m-headwind-9"] > energy["straight-200m-tailwind-9"]


def test_runs_flown_side_by_side_replay_alone() -> None:
    """From BATCH_LANES runs on, simulate_batch flies them in lane blocks: still run by run."""
    from engine.montecarlo import BATCH_LANES

    n = BATCH_LANES + 1
    spec = MonteCarloSpec(runs=n, seed=11, disturbances=PAPER_DISTURBANCES)
    mc = run_monte_carlo(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST, spec)
    for k in (0, BATCH_LANES - 1, BATCH_LANES):
        vehicle, wind, offset = mc.table.inputs(k)
        alone = simulate(SHORT_TRIANGLE.mission, vehicle, wind, FAST, initial_offset=offset)
        assert alone.energy_j == mc.result("energy_j")[k], k
        assert alone.flight_time_s == mc.result("flight_time_s")[k], k


def test_a_bad_run_late_in_a_monte_carlo_raises_before_any_run_flies() -> None:
    """Every run's inputs are checked before the first flies: with a run k >= 48 of 100 the
    first whose drawn mass cannot hover (too heavy, or so light that the rotors idle), the
    call raises naming the parameter and no run
    wrote progress."""
    def first_bad(seed: int) -> int | None:
        spec = MonteCarloSpec(runs=100, seed=seed, disturbances=Disturbances(mass_kg=Normal(0, 2)))
        for k, row in enumerate(draw_runs(spec, M690A, WindSpec()).values):
            try:
                run_inputs(M690A, WindSpec(), row, 0)
            except InvalidParameterError:
                return k
        return None

    seed = next(s for s in range(2000) if (first_bad(s) or 0) >= 48)
    spec = MonteCarloSpec(runs=100, seed=seed, disturbances=Disturbances(mass_kg=Normal(0, 2)))
    shared = np.zeros(101)
    with pytest.raises(InvalidParameterError, match=r"disturbances\.(mass_kg|rotor_speed_min)"):
        run_monte_carlo(SHORT_TRIANGLE.mission, M690A, WindSpec(), FAST, spec, threads=2,
                        shared=shared)  # fmt: skip
    assert not shared.any()
