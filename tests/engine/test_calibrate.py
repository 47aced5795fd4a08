"""``engine.calibrate``: the secant on k_m reaches the measured energy, for the preset's
navigation and for another one (issue 17: k_m goes with the navigation model)."""

from __future__ import annotations

from dataclasses import replace

import pytest

from engine.api import FAST_OPTIONS, simulate
from engine.calibrate import calibrate_torque_coefficient, main
from engine.presets import M690A
from engine.reference import LONG_SURVEY, LONG_SURVEY_MEASURED_ENERGY_J


def _nav(navigation: str):
    return M690A.with_changes(autopilot=replace(M690A.autopilot, navigation=navigation))


def test_calibration_reaches_the_measured_energy_for_each_navigation_model():
    k = {}
    for nav in ("lookahead", "arducopter"):
        k[nav], energy = calibrate_torque_coefficient(_nav(nav), options=FAST_OPTIONS)
        assert energy == pytest.approx(LONG_SURVEY_MEASURED_ENERGY_J, rel=1e-6)
        trial = _nav(nav).with_changes(torque_coefficient=k[nav])
        flown = simulate(LONG_SURVEY.mission, trial, LONG_SURVEY.wind, FAST_OPTIONS).energy_j
        assert flown == pytest.approx(LONG_SURVEY_MEASURED_ENERGY_J, rel=1e-6)
    # The S-curve flies the survey ~10 s faster: a higher mean power, so a higher k_m.
    assert k["arducopter"] > k["lookahead"] * 1.005


def test_main_rejects_an_unknown_navigation_model(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--navigation", "glide"])
    assert exit_.value.code == 2
    assert "invalid choice: 'glide'" in capsys.readouterr().err
