"""Physics of the right-hand side: signs and units that a wrong formula would break."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.core import layout as L
from engine.presets import M690A
from engine.vehicle import VehicleParams

from .helpers import hover_state, rates

G = 9.80665


def test_hover_trim_balances_weight() -> None:
    ds, aux = rates(M690A, hover_state(M690A))
    assert aux[L.A_THRUST] == pytest.approx(M690A.mass_kg * G, rel=1e-12)
    np.testing.assert_allclose(ds[L.S_U : L.S_R + 1], 0.0, atol=1e-12)
    # ~3700 rpm, as REFERENCE.md §9 estimates for the M690A.
    assert M690A.hover_rotor_speed_rad_s() * 60 / (2 * math.pi) == pytest.approx(3697, abs=5)


def test_free_fall_without_thrust_accelerates_down_at_g() -> None:
    s = np.zeros(L.NX)
    s[L.S_Z] = -100.0
    ds, aux = rates(M690A, s)
    assert ds[L.S_W] == pytest.approx(G, rel=1e-12)
    assert ds[L.S_U] == 0.0 and ds[L.S_V] == 0.0
    assert aux[L.A_PPROP] == 0.0  # rotors at rest draw nothing


def test_tilted_free_fall_gravity_in_body_axes() -> None:
    s = np.zeros(L.NX)
    s[L.S_THETA] = math.radians(30)  # nose up: gravity has a -x body component (Eq. 8)
    ds, _ = rates(M690A, s)
    assert ds[L.S_U] == pytest.approx(-G * math.sin(math.radians(30)))
    assert ds[L.S_W] == pytest.approx(G * math.cos(math.radians(30)))


def test_body_moving_north_in_still_air_decelerates() -> None:
    s = hover_state(M690A)
    s[L.S_U] = 10.0
    ds, aux = rates(M690A, s)
    assert ds[L.S_U] < 0.0
    assert aux[L.A_AIRSPEED] == pytest.approx(10.0)
    # Fuselage drag q S C_D plus four rotor drags ΔX(10 m/s), Eq. 10 and 22.
    rotor_drag = (1.207e-4 * 1000 - 2.507e-3 * 100 + 4.553e-2 * 10) * 4
    fuselage = 0.5 * 1.225 * 100 * M690A.fuselage_area_m2 * M690A.fuselage_drag_coefficient
    assert ds[L.S_U] == pytest.approx(-(rotor_drag + fuselage) / M690A.mass_kg, rel=1e-9)


def test_wind_from_north_pushes_a_hovering_body_south() -> None:
    ds, aux = rates(M690A, hover_state(M690A), wind_ned=(-8.0, 0.0, 0.0))  # from 0°, Eq. 24
    assert ds[L.S_U] < 0.0
    assert aux[L.A_AIRSPEED] == pytest.approx(8.0)


def test_forward_flight_correction_adds_lift() -> None:
    s = hover_state(M690A)
    s[L.S_U] = 5.0
    ds, _ = rates(M690A, s)
    assert ds[L.S_W] < 0.0  # ΔT(5 m/s) < 0: net upward force at hover rotor speed
    off = M690A.with_changes(rotor_corrections=False)
    ds_off, _ = rates(off, s)
    assert ds_off[L.S_W] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize(
    ("faster", "axis", "sign"),
    [
        ((0, 1), L.S_P, -1),  # right rotors faster: rolls left
        ((2, 3), L.S_P, +1),  # left rotors faster: rolls right
        ((0, 3), L.S_Q, +1),  # front rotors faster: pitches nose up
        ((1, 2), L.S_Q, -1),
        ((0, 2), L.S_R, +1),  # CCW rotors 1 and 3 faster: reaction torque yaws right
        ((1, 3), L.S_R, -1),
    ],
)
def test_rotor_differences_turn_the_right_way(
    faster: tuple[int, int], axis: int, sign: int
) -> None:
    s = hover_state(M690A)
    for i in faster:
        s[L.S_OMEGA + i] *= 1.05
    ds, _ = rates(M690A, s)
    assert np.sign(ds[axis]) == sign
    others = [a for a in (L.S_P, L.S_Q, L.S_R) if a != axis]
    assert all(abs(ds[a]) < 1e-9 * abs(ds[axis]) for a in others)


def test_products_of_inertia_couple_the_axes() -> None:
    v = M690A.with_changes(ixz_kg_m2=0.02)
    s = hover_state(v)
    s[L.S_OMEGA] *= 1.05
    s[L.S_OMEGA + 1] *= 1.05  # pure roll moment
    ds, _ = rates(v, s)
    assert ds[L.S_R] != 0.0  # J⁻¹ mixes roll moment into yaw acceleration


def test_euler_kinematics_yaw_rate_when_level() -> None:
    s = hover_state(M690A)
    s[L.S_R] = 0.5
    s[L.S_PSI] = 1.0
    s[L.S_U] = 2.0
    ds, _ = rates(M690A, s)
    assert ds[L.S_PSI] == pytest.approx(0.5)
    assert ds[L.S_X] == pytest.approx(2.0 * math.cos(1.0))
    assert ds[L.S_Y] == pytest.approx(2.0 * math.sin(1.0))


def test_motor_lag_first_order() -> None:
    s = hover_state(M690A)
    cmd = s[L.S_OMEGA : L.S_OMEGA + 4] + 50.0
    ds, _ = rates(M690A, s, omega_cmd=cmd)
    np.testing.assert_allclose(ds[L.S_OMEGA : L.S_OMEGA + 4], 50.0 / 0.05)


def test_shaft_power_matches_eq_55_to_57() -> None:
    s = hover_state(M690A)
    ds, aux = rates(M690A, s)
    om = s[L.S_OMEGA]
    tau = M690A.torque_constant_n_m_s2() * om**2 + M690A.viscous_loss_n_m_s * om
    rpm = om * 60 / (2 * math.pi)
    a = M690A.efficiency_coefficients
    eff = sum(c * rpm**k for k, c in enumerate(a))
    assert 0.9 < eff < 1.0
    assert aux[L.A_PPROP] == pytest.approx(4 * tau * om / eff, rel=1e-12)
    assert aux[L.A_I1] == pytest.approx(tau / M690A.motor_torque_constant_n_m_a)
    power = aux[L.A_PPROP] + M690A.avionics_power_w
    assert ds[L.S_ENERGY] == pytest.approx(power)
    assert aux[L.A_UBAT] * aux[L.A_IBAT] == pytest.approx(power, rel=1e-12)  # P = U I exactly


def test_decelerating_rotor_draws_no_negative_power() -> None:
    s = hover_state(M690A)
    _, aux = rates(M690A, s, omega_cmd=np.zeros(4))  # spin-down: I_zp Ω' ≪ 0
    assert aux[L.A_PPROP] == 0.0
    regen = M690A.with_changes(regenerative_braking=True)
    _, aux_r = rates(regen, s, omega_cmd=np.zeros(4))
    assert aux_r[L.A_PPROP] < 0.0


def test_efficiency_floor_keeps_power_finite_at_low_speed() -> None:
    s = hover_state(M690A)
    s[L.S_OMEGA : L.S_OMEGA + 4] = 10.0  # ~95 rpm: the polynomial gives 0.039 < floor
    _, aux = rates(M690A, s)
    tau = M690A.torque_constant_n_m_s2() * 100 + M690A.viscous_loss_n_m_s * 10
    assert aux[L.A_PPROP] == pytest.approx(4 * tau * 10 / M690A.efficiency_floor, rel=1e-9)


def test_vehicle_parameters_validated_with_field_names() -> None:
    from engine.errors import InvalidParameterError

    with pytest.raises(InvalidParameterError, match="mass_kg") as e:
        VehicleParams(mass_kg=-1.0)
    assert e.value.field == "mass_kg"
    with pytest.raises(InvalidParameterError, match="battery_capacity_ah"):
        VehicleParams(battery_capacity_ah=0.0)
    with pytest.raises(InvalidParameterError, match="ixx_kg_m2"):
        VehicleParams(ixx_kg_m2=float("nan"))
    with pytest.raises(InvalidParameterError, match="cannot fly"):
        VehicleParams(mass_kg=40.0)
    with pytest.raises(InvalidParameterError, match="efficiency_coefficients"):
        VehicleParams(efficiency_coefficients=(1.0, 2.0))
    with pytest.raises(InvalidParameterError, match="not a vehicle parameter"):
        VehicleParams.from_dict({"mass": 3.0})
    assert VehicleParams.from_dict(M690A.to_dict()) == M690A
