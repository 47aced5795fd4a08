"""A single run's turbulence drawn for a first horizon only (``engine.api.simulate``), the
run flown again with all of it when it outlives the horizon: bit for bit the run with the
whole draw, in both cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

import engine.api as api
from engine.api import SimOptions, WindSpec, simulate
from engine.core import layout as L
from engine.core.wind import dryden_filters, dryden_ned, dryden_scales
from engine.mission import MissionSpec
from engine.presets import M690A
from engine.reference import SHORT_TRIANGLE
from engine.turbulence import draw_noise, draw_streams, steps_within

FAST = SimOptions(dt_s=0.01)


def test_a_shorter_draw_is_the_start_of_a_longer_one_and_the_filter_is_causal() -> None:
    short, long = draw_streams((3, 14, 159), 400), draw_streams((3, 14, 159), 1000)
    for s, lo in zip(short, long, strict=True):
        assert s.shape == (401, 2) and lo.shape == (1001, 2)
        np.testing.assert_array_equal(s, lo[:401])
    np.testing.assert_array_equal(np.stack(long), draw_noise((3, 14, 159), 1000))
    ad, ld, c, l0 = dryden_filters(*dryden_scales(30.0, 7.0), 12.0, 0.02)
    out_short, out_long, out_3d = np.empty((400, 3)), np.empty((1000, 3)), np.empty((1000, 3))
    dryden_ned(ad, ld, c, l0, short, 0.6, 0.8, out_short)
    dryden_ned(ad, ld, c, l0, long, 0.6, 0.8, out_long)
    dryden_ned(ad, ld, c, l0, np.stack(long), 0.6, 0.8, out_3d)  # one array or three: the same
    np.testing.assert_array_equal(out_short, out_long[:400])
    np.testing.assert_array_equal(out_3d, out_long)


@pytest.mark.parametrize("dt_s, turb_dt_s", [(0.01, 0.02), (0.001, 0.02), (0.02, 0.02),
                                             (0.003, 0.02), (0.005, 0.1)])  # fmt: skip
def test_steps_within_is_the_first_step_one_sample_short_of_the_last(dt_s, turb_dt_s) -> None:
    for n in (3, 4, 50, 76_003, 122_302):
        m = steps_within(n, turb_dt_s, dt_s)
        assert m * dt_s / turb_dt_s >= n - 2
        assert (m - 1) * dt_s / turb_dt_s < n - 2
        # So every step before m interpolates below the capped last index: the kernel's
        # index and weight are those of any longer series.
        x = (m - 1) * dt_s / turb_dt_s
        assert min(int(x), n - 2) == int(x) and int(x) + 1 <= n - 2
    assert steps_within(2, turb_dt_s, dt_s) == 0


def _flights(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The max_steps of each kernel call ``simulate`` makes (a spy on the real kernel)."""
    calls: list[int] = []
    real = api.fly

    def spy(runs, flight, outputs, r0):  # type: ignore[no-untyped-def]
        calls.append(int(runs.max_steps[0]))
        return real(runs, flight, outputs, r0)

    monkeypatch.setattr(api, "fly", spy)
    return calls


def _whole_draw(monkeypatch: pytest.MonkeyPatch, *args, **kwargs):  # type: ignore[no-untyped-def]
    """``simulate`` with the turbulence of the whole time limit (the horizon = the limit):
    the one flight of the engine before the horizon."""
    with monkeypatch.context() as m:
        m.setattr(api, "first_horizon_s", lambda nominal_s, t_max_s: t_max_s)
        return simulate(*args, **kwargs)


def _assert_same(got, want) -> None:  # type: ignore[no-untyped-def]
    assert got.outcome == want.outcome
    assert got.energy_j == want.energy_j
    assert got.flight_time_s == want.flight_time_s and got.steps == want.steps
    assert got.summary() == want.summary()
    assert got.waypoints == want.waypoints
    np.testing.assert_array_equal(got.series, want.series)


def test_a_run_within_the_horizon_flies_once_and_equals_the_whole_draw(monkeypatch) -> None:
    mission, wind = SHORT_TRIANGLE.mission, SHORT_TRIANGLE.wind
    want = _whole_draw(monkeypatch, mission, M690A, wind, FAST)
    calls = _flights(monkeypatch)
    got = simulate(mission, M690A, wind, FAST)
    assert got.outcome == "completed"
    assert len(calls) == 1 and calls[0] < math.ceil(want.flight_time_s * 2 / FAST.dt_s)
    _assert_same(got, want)


def test_a_horizon_that_ends_right_after_the_flight_is_enough(monkeypatch) -> None:
    """The tightest horizon: half a sample past the flight's end; its last steps read the
    samples just before the short draw's end. One flight, the whole draw's result."""
    mission, wind = SHORT_TRIANGLE.mission, SHORT_TRIANGLE.wind
    want = _whole_draw(monkeypatch, mission, M690A, wind, FAST)
    horizon = want.flight_time_s + 0.5 * wind.turbulence_dt_s
    monkeypatch.setattr(api, "first_horizon_s", lambda nominal_s, t_max_s: horizon)
    calls = _flights(monkeypatch)
    got = simulate(mission, M690A, wind, FAST)
    assert len(calls) == 1
    _assert_same(got, want)


def test_a_run_past_the_horizon_is_flown_again_with_all_its_turbulence(monkeypatch) -> None:
    mission, wind = SHORT_TRIANGLE.mission, SHORT_TRIANGLE.wind
    want = _whole_draw(monkeypatch, mission, M690A, wind, FAST)
    horizon = want.flight_time_s - 2 * wind.turbulence_dt_s  # ends two samples too early
    monkeypatch.setattr(api, "first_horizon_s", lambda nominal_s, t_max_s: horizon)
    calls = _flights(monkeypatch)
    shared = np.zeros(2)
    got = simulate(mission, M690A, wind, FAST, shared=shared)
    assert len(calls) == 2 and calls[0] < calls[1]
    assert calls[0] == steps_within(math.ceil(horizon / wind.turbulence_dt_s) + 2,
                                    wind.turbulence_dt_s, FAST.dt_s)  # fmt: skip
    _assert_same(got, want)
    assert shared[1] == got.flight_time_s  # the progress slot ends at the flight's end


def test_a_run_in_a_head_wind_it_cannot_beat_times_out_as_with_the_whole_draw(monkeypatch):
    """The default horizon, a flight that outlives it: 15 m/s against a 3 m/s cruise, the
    vehicle never arrives and flies to its time limit."""
    mission = MissionSpec(np.array([[0.0, 0.0, -10.0], [60.0, 0.0, -10.0]]),
                          cruise_speed_m_s=3.0)  # fmt: skip
    wind = WindSpec(speed_m_s=15.0, from_azimuth_rad=0.0, turbulence=True)  # from the north
    options = SimOptions(dt_s=0.01, output_rate_hz=2.0)
    want = _whole_draw(monkeypatch, mission, M690A, wind, options)
    calls = _flights(monkeypatch)
    got = simulate(mission, M690A, wind, options)
    assert got.outcome == "time_limit"
    assert len(calls) == 2
    _assert_same(got, want)


def test_a_run_without_turbulence_flies_once_to_its_limit(monkeypatch) -> None:
    calls = _flights(monkeypatch)
    result = simulate(SHORT_TRIANGLE.mission, M690A, WindSpec(speed_m_s=3.0), FAST)
    assert result.outcome == "completed" and len(calls) == 1
    assert result.steps < calls[0] and result.summary()["outcome"] == "completed"
    assert calls[0] == math.ceil(api.time_limit_s(FAST, result.route, M690A) / FAST.dt_s)
    assert result.series.shape[1] == L.NOUT


@pytest.mark.parametrize("dt_s", [0.01, 0.003])
def test_every_horizon_around_the_flight_end_gives_the_whole_draw(monkeypatch, dt_s) -> None:
    """Horizons from four samples before the flight's end to two after, a quarter sample
    apart: each run flown once or twice, all equal to the whole draw's. A horizon rule that
    lets the last step read the held last sample of a short draw differs here at 3 ms, a
    step between the samples (at 10 ms the last step falls on a sample, where the held value
    happens to interpolate to the same bits)."""
    mission, wind = SHORT_TRIANGLE.mission, SHORT_TRIANGLE.wind
    options = SimOptions(dt_s=dt_s)
    want = _whole_draw(monkeypatch, mission, M690A, wind, options)
    calls = _flights(monkeypatch)
    flights = []
    for j in range(-16, 9):
        horizon = want.flight_time_s + j * 0.25 * wind.turbulence_dt_s
        monkeypatch.setattr(api, "first_horizon_s", lambda nominal_s, t_max_s, h=horizon: h)
        calls.clear()
        _assert_same(simulate(mission, M690A, wind, options), want)
        flights.append(len(calls))
    assert flights[0] == 2 and flights[-1] == 1 and sorted(flights, reverse=True) == flights
