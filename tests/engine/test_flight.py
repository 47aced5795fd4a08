"""Whole flights: autopilot directions, guidance, energy bookkeeping, outcomes, repeatability."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.api import SimOptions, WindSpec, simulate
from engine.mission import MissionSpec
from engine.presets import M690A
from engine.reference import SHORT_TRIANGLE


def _hop(target_ned, *, yaw=0.0, seconds=3.0, **kw):
    mission = MissionSpec(
        np.array([[0.0, 0.0, -10.0], target_ned]), takeoff=False, return_to_start=False, land=False
    )
    opts = SimOptions(initial_yaw_rad=yaw, max_flight_time_s=seconds, output_rate_hz=50, **kw)
    return simulate(mission, M690A, options=opts)


def test_command_east_rolls_right() -> None:
    r = _hop([0.0, 60.0, -10.0], yaw=0.0)
    assert r.outcome == "time_limit"
    assert r.column("roll_rad").max() > math.radians(5)
    assert r.column("roll_rad").min() > -math.radians(3)
    assert r.column("ve_m_s")[-1] > 1.0


def test_command_north_pitches_nose_down() -> None:
    r = _hop([60.0, 0.0, -10.0], yaw=0.0)
    assert r.column("pitch_rad").min() < -math.radians(5)
    assert r.column("pitch_rad").max() < math.radians(1)
    assert r.column("vn_m_s")[-1] > 1.0


def test_yaw_command_turns_right_towards_an_eastern_carrot() -> None:
    r = _hop([0.0, 60.0, -10.0], yaw=0.0, seconds=6.0)
    assert r.column("r_rad_s").max() > 0.3
    assert r.column("yaw_rad")[-1] == pytest.approx(math.pi / 2, abs=0.1)


def test_climb_and_descent_respect_the_paper_limits() -> None:
    r = simulate(
        MissionSpec(np.array([[0.0, 0.0, -30.0]])), M690A, options=SimOptions(output_rate_hz=50)
    )
    assert r.outcome == "completed"
    vd = r.column("vd_m_s")
    # Climb 2 m/s and descent 2.4 m/s commanded; the vertical-speed PI loop overshoots ~10 %.
    assert vd.min() == pytest.approx(-2.0, abs=0.25)
    assert vd.max() == pytest.approx(2.4, abs=0.25)
    assert np.median(vd[vd < -1.5]) == pytest.approx(-2.0, abs=0.05)
    assert abs(r.column("z_m")[-1]) < 0.3  # landed


def test_tilt_stays_within_fifteen_degrees_in_wind() -> None:
    ref = SHORT_TRIANGLE
    r = simulate(ref.mission, M690A, WindSpec(9.0, 1.0, turbulence=True), SimOptions(dt_s=0.005))
    assert r.outcome == "completed"
    tilt = np.maximum(abs(r.column("roll_rad")), abs(r.column("pitch_rad")))
    assert tilt.max() < math.radians(16.5)  # ±15° command, small overshoot of the inner loop


def test_waypoints_are_visited_in_order_and_the_flight_returns_home() -> None:
    ref = SHORT_TRIANGLE
    r = simulate(ref.mission, M690A, ref.wind)
    assert r.outcome == "completed"
    pos = np.column_stack([r.column("x_m"), r.column("y_m"), r.column("z_m")])
    for wp in ref.mission.waypoints_ned_m:
        assert np.min(np.linalg.norm(pos - wp, axis=1)) < ref.mission.waypoint_radius_m + 0.1
    legs = r.column("leg")
    assert np.all(np.diff(legs) >= 0) and legs[-1] == r.route.shape[0] - 1
    assert np.hypot(pos[-1, 0], pos[-1, 1]) < 1.0 and abs(pos[-1, 2]) < 0.3


def test_hold_time_adds_hover_time() -> None:
    wps = np.array([[0.0, 0.0, -10.0], [20.0, 0.0, -10.0]])
    plain = simulate(MissionSpec(wps), M690A, options=SimOptions(dt_s=0.005))
    held = simulate(
        MissionSpec(wps, hold_s=np.array([0.0, 15.0])), M690A, options=SimOptions(dt_s=0.005)
    )
    assert held.flight_time_s - plain.flight_time_s == pytest.approx(15.0, abs=1.0)


def test_energy_equals_the_integral_of_power() -> None:
    ref = SHORT_TRIANGLE
    r = simulate(ref.mission, M690A, ref.wind, SimOptions(output_rate_hz=1000))
    power = r.column("propulsion_power_w") + r.column("avionics_power_w")
    integral = np.trapezoid(power, r.column("time_s"))
    assert integral == pytest.approx(r.energy_j, rel=2e-3)
    assert r.column("energy_j")[-1] == pytest.approx(r.energy_j, rel=1e-3)
    ui = np.trapezoid(
        r.column("battery_voltage_v") * r.column("battery_current_a"), r.column("time_s")
    )
    assert ui == pytest.approx(r.energy_j, rel=2e-3)
    assert r.charge_ah == pytest.approx(
        np.trapezoid(r.column("battery_current_a"), r.column("time_s")) / 3600, rel=2e-3
    )


def test_seeded_turbulent_run_is_bit_for_bit_repeatable() -> None:
    ref = SHORT_TRIANGLE
    a = simulate(ref.mission, M690A, ref.wind, SimOptions(dt_s=0.005))
    b = simulate(ref.mission, M690A, ref.wind, SimOptions(dt_s=0.005))
    assert np.array_equal(a.series, b.series) and a.energy_j == b.energy_j
    other = WindSpec(ref.wind.speed_m_s, ref.wind.from_azimuth_rad, True, seeds=(1, 2, 3))
    c = simulate(ref.mission, M690A, other, SimOptions(dt_s=0.005))
    assert c.energy_j != a.energy_j


def test_small_battery_depletes_with_time_and_place_reported() -> None:
    tiny = M690A.with_changes(battery_capacity_ah=0.4)
    wps = np.array([[0.0, 0.0, -20.0], [300.0, 0.0, -20.0]])
    r = simulate(MissionSpec(wps), tiny, options=SimOptions(dt_s=0.005))
    assert r.outcome == "battery_depleted"
    assert r.reason in (
        "battery voltage fell to the cut-off voltage",
        "state of charge reached 0 %",
    )
    assert 0.0 < r.flight_time_s < 300.0
    assert r.end_position_ned_m[2] < -1.0  # depleted in the air, where it happened
    assert r.min_voltage_v <= tiny.battery_cutoff_v + 0.05


def test_initial_soc_lowers_final_soc() -> None:
    wps = np.array([[0.0, 0.0, -10.0]])
    full = simulate(MissionSpec(wps), M690A, options=SimOptions(dt_s=0.01))
    half = simulate(MissionSpec(wps), M690A, options=SimOptions(dt_s=0.01, initial_soc=0.5))
    assert half.final_soc_pct == pytest.approx(full.final_soc_pct - 50.0, abs=0.2)
    assert half.min_voltage_v < full.min_voltage_v


def test_paper_gains_are_selectable_and_reported_honestly() -> None:
    from engine.vehicle import AutopilotParams

    paper = M690A.with_changes(autopilot=AutopilotParams(gains="paper"))
    r = simulate(
        MissionSpec(np.array([[0.0, 0.0, -10.0]])),
        paper,
        options=SimOptions(dt_s=0.005, max_flight_time_s=60),
    )
    # As printed (rotor speeds in rad/s) the paper's gains do not fly this model: the run ends
    # as an outcome, not as an exception.
    assert r.outcome in ("diverged", "battery_depleted", "time_limit")


@pytest.mark.parametrize("dt", [0.0005, 0.002, 0.005, 0.01, 0.02])
def test_every_allowed_step_is_close_to_one_millisecond(dt: float) -> None:
    """Short triangle, against dt = 1 ms: -0.015 % at 5 ms, -0.04 % at 10 ms, -0.06 % at 20 ms
    (the largest step allowed; 50 ms gave -0.12 %)."""
    ref = SHORT_TRIANGLE
    base = _baseline_energy()
    r = simulate(ref.mission, M690A, ref.wind, SimOptions(dt_s=dt))
    assert r.outcome == "completed"
    assert r.energy_j == pytest.approx(base, rel=1e-3)


_BASE: dict[str, float] = {}


def _baseline_energy() -> float:
    if "e" not in _BASE:
        ref = SHORT_TRIANGLE
        _BASE["e"] = simulate(ref.mission, M690A, ref.wind, SimOptions(dt_s=0.001)).energy_j
    return _BASE["e"]
