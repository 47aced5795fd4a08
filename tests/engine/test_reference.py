"""The paper's long flight, reconstructed: the calibration holds and the geometry matches."""

from __future__ import annotations

import numpy as np
import pytest

from engine.api import FAST_OPTIONS, SimOptions, simulate
from engine.mission import build_route
from engine.presets import M690A, M690A_TORQUE_COEFFICIENT
from engine.reference import (
    LONG_SURVEY,
    LONG_SURVEY_MEASURED_ENERGY_J,
    REFERENCE_MISSIONS,
    SHORT_TRIANGLE,
)


@pytest.fixture(scope="module")
def long_run():
    return simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, SimOptions())


def test_long_survey_geometry_is_the_papers() -> None:
    wps = LONG_SURVEY.mission.waypoints_ned_m
    legs = np.diff(wps[:, :2], axis=0)
    lengths = np.hypot(legs[:, 0], legs[:, 1])
    ns = (abs(legs[:, 1]) < 1e-6) & (lengths > 100)
    ew = (abs(legs[:, 0]) < 1e-6) & (lengths > 100)
    assert ns.sum() == 9 and ew.sum() == 13  # 22 survey legs
    assert len(wps) == 43  # 47 in the paper, with take-off, return and landing points
    assert build_route(LONG_SURVEY.mission).shape[0] == 45


@pytest.mark.slow
def test_calibrated_torque_coefficient_reproduces_the_measured_energy(long_run) -> None:
    assert M690A.torque_coefficient == M690A_TORQUE_COEFFICIENT
    assert long_run.outcome == "completed"
    assert long_run.energy_j == pytest.approx(LONG_SURVEY_MEASURED_ENERGY_J, rel=1e-4)
    # What the reconstruction gives beyond the calibrated energy (see README): shorter than the
    # 1271.55 s flown, the pack two-thirds full at the end.
    assert 1100.0 < long_run.flight_time_s < 1300.0
    assert 60.0 < long_run.final_soc_pct < 70.0


@pytest.mark.slow
def test_fast_mode_stays_within_half_a_permille_of_one_millisecond(long_run) -> None:
    fast = simulate(LONG_SURVEY.mission, M690A, LONG_SURVEY.wind, FAST_OPTIONS)
    assert fast.energy_j == pytest.approx(long_run.energy_j, rel=5e-4)


def test_controller_rate_changes_energy_by_under_a_hundredth_percent() -> None:
    ref = SHORT_TRIANGLE
    every = simulate(ref.mission, M690A, ref.wind, SimOptions(controller_rate_hz=None))
    at500 = simulate(ref.mission, M690A, ref.wind, SimOptions(controller_rate_hz=500))
    assert at500.energy_j == pytest.approx(every.energy_j, rel=1e-4)


def test_reference_missions_by_name() -> None:
    assert set(REFERENCE_MISSIONS) == {"long-survey", "short-triangle"}
    r = simulate(SHORT_TRIANGLE.mission, M690A, SHORT_TRIANGLE.wind, FAST_OPTIONS)
    assert r.outcome == "completed" and r.route.shape[0] == 10  # the paper's 10 waypoints
