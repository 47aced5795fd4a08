"""``simulate_batch(first_horizon=True)``: each run's turbulence for its first horizon only, the
runs that outlive it flown again (alone, or their block again): every run bit for bit the
run with all of its turbulence; the Monte-Carlo (which asks for it) unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import engine.batch as batch_mod
from engine.api import SimOptions, WindSpec
from engine.batch import simulate_batch
from engine.core.loop import LANES
from engine.mission import MissionSpec
from engine.montecarlo import MonteCarloSpec, run_monte_carlo
from engine.presets import M690A

#: 60 m north at 3 m/s: a 15 m/s wind from the north makes it time out (218 s, past its first
#: horizon of 121.5 s); 4 m/s from anywhere it completes in ~50 s.
LINE = MissionSpec(np.array([[0.0, 0.0, -10.0], [60.0, 0.0, -10.0]]), cruise_speed_m_s=3.0)
OPTIONS = SimOptions(dt_s=0.01, output_rate_hz=2.0)


def _winds(n: int, strong: set[int]) -> list[WindSpec]:
    return [WindSpec(speed_m_s=15.0 if i in strong else 4.0, from_azimuth_rad=0.0 if i in strong
                     else 0.4 * i, turbulence=i % 5 != 4, seeds=(i % 3, 7, 11 + i % 2))
            for i in range(n)]  # fmt: skip


def _kernel_calls(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, int]]:
    """(kernel, runs) of each kernel call of the batch (a spy on the real kernels)."""
    calls: list[tuple[str, int]] = []
    for name in ("fly", "fly_quad", "fly_block"):
        real = getattr(batch_mod, name)

        def spy(runs, flight, outputs, r0, _real=real, _name=name):  # type: ignore[no-untyped-def]
            calls.append((_name, int(runs.state0.shape[0])))
            return _real(runs, flight, outputs, r0)

        monkeypatch.setattr(batch_mod, name, spy)
    return calls


def _assert_same(got, want) -> None:  # type: ignore[no-untyped-def]
    np.testing.assert_array_equal(got.summaries, want.summaries)
    np.testing.assert_array_equal(got.n_rows, want.n_rows)
    np.testing.assert_array_equal(got.series, want.series)  # NaN after each run's end alike


@pytest.mark.parametrize("strong, again", [
    (set(), []),                                    # none outlives it: one pass
    ({3, 17}, [("fly", 1), ("fly", 1)]),            # two alone: one of the block, one left over
    (set(range(9)), [("fly_block", LANES)]),        # most of a block: the block again
    ({16, 17}, [("fly_quad", 2)]),                  # the padded 4-lane call's both: it again
])  # fmt: skip
def test_runs_past_the_first_horizon_are_flown_again_bit_for_bit(monkeypatch, strong, again):
    n = LANES + 2
    winds = _winds(n, strong)
    vehicles = [M690A.with_changes(mass_kg=M690A.mass_kg * (1.0 + 0.01 * i)) for i in range(n)]
    want = simulate_batch(LINE, vehicles, winds, OPTIONS, threads=2)
    calls = _kernel_calls(monkeypatch)
    got = simulate_batch(LINE, vehicles, winds, OPTIONS, threads=2, first_horizon=True)
    first = [("fly_block", LANES), ("fly_quad", 2)]  # the 2 left over in a padded 4-lane call
    assert sorted(calls) == sorted(first + again)
    _assert_same(got, want)
    assert [got.outcomes[i] == "time_limit" for i in range(n)] == [i in strong for i in range(n)]


def test_a_forced_short_horizon_flies_every_run_again_with_the_same_results(monkeypatch):
    """A test horizon of a third of each run's nominal flight: every turbulent run reaches
    it; flown again, every run is the one with all of its turbulence. Progress slots end at
    each run's end, as in one pass."""
    n = LANES + 3
    winds, vehicles = _winds(n, set()), [M690A] * n
    shared_want, shared_got = np.zeros(n + 1), np.zeros(n + 1)
    want = simulate_batch(LINE, vehicles, winds, OPTIONS, shared=shared_want)
    monkeypatch.setattr(batch_mod, "first_horizon_s", lambda nominal_s, t_max_s: nominal_s / 3)
    calls = _kernel_calls(monkeypatch)
    got = simulate_batch(LINE, vehicles, winds, OPTIONS, shared=shared_got, first_horizon=True)
    # The block and the padded 4-lane call (3 runs), each flown again whole (most of their
    # runs reached the horizon: cheaper than alone).
    assert sorted(calls) == sorted([("fly_block", LANES), ("fly_quad", 3)] * 2)
    _assert_same(got, want)
    np.testing.assert_array_equal(shared_got, shared_want)


def test_a_monte_carlo_is_unchanged_by_its_first_horizon(monkeypatch):
    """The Monte-Carlo flies its batches with ``first_horizon=True``: its runs the same as
    with the whole draw (a horizon at the time limit), and the same with a test horizon so
    short that every run is flown again."""
    spec = MonteCarloSpec(runs=LANES + 2, seed=5)
    wind = WindSpec(speed_m_s=6.0, from_azimuth_rad=1.0, turbulence=True)

    def mc():  # type: ignore[no-untyped-def]
        return run_monte_carlo(LINE, M690A, wind, OPTIONS, spec, threads=2)

    got = mc()
    with monkeypatch.context() as m:
        m.setattr(batch_mod, "first_horizon_s", lambda nominal_s, t_max_s: t_max_s)
        whole = mc()
    monkeypatch.setattr(batch_mod, "first_horizon_s", lambda nominal_s, t_max_s: nominal_s / 3)
    calls = _kernel_calls(monkeypatch)
    again = mc()
    assert sorted(calls) == sorted([("fly_block", LANES), ("fly_quad", 2)] * 2)  # flown again
    for other in (whole, again):
        np.testing.assert_array_equal(got.status, other.status)
        np.testing.assert_array_equal(got.results, other.results)
        np.testing.assert_array_equal(got.soc_pct, other.soc_pct)
        np.testing.assert_array_equal(got.voltage_v, other.voltage_v)
