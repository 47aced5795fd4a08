"""Vehicle parameters: a validated, frozen set with SI units in the names.

:class:`VehicleParams` holds everything the model needs about one quadrotor; ``to_array`` packs
it into the kernel's parameter vector (layout ``engine.core.layout.V_*``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from engine.chemistry import PACK_FIELDS, PackSpec, pack_fields
from engine.core import layout as L
from engine.errors import InvalidParameterError

__all__ = ["NAVIGATION_MODELS", "AutopilotParams", "VehicleParams"]

#: The values of ``AutopilotParams.navigation``.
NAVIGATION_MODELS = ("lookahead", "arducopter", "arducopter_legacy", "px4")

RAD_S_PER_RPM = 2.0 * math.pi / 60.0

#: Motor + ESC efficiency polynomial of the M690A, a0..a5 with the rotor speed in rpm
#: (Eq. 57; the paper prints the constant term as a second "a1").
M690A_EFFICIENCY = (-6.304e-3, 4.759e-4, 3.328e-8, -5.824e-11, 1.173e-14, -7.349e-19)

#: The M690A's pack from what the paper tells (4S Li-ion, 29.7 Ah, nominal 14.8 V = 3.7 V per
#: cell, an NMC figure): six 4.95 Ah cells in parallel is an estimate (29.7 = 6 x 4.95, the
#: Samsung 50E class); the resistance and cut-off are the chemistry's defaults
#: (``engine.chemistry.CURVES["li-ion-nmc"]``). The paper's Table 4 values are the preset
#: ``M690A_table4`` (``engine.presets``).
M690A_PACK = PackSpec("li-ion-nmc", cells_series=4, cells_parallel=6, capacity_ah=29.7)
_PACK = pack_fields(M690A_PACK)


@dataclass(frozen=True)
class AutopilotParams:
    """Autopilot limits and how its gains are chosen.

    Parameters
    ----------
    gains : {"derived", "paper"}
        ``"derived"`` (default): gains computed from the vehicle so every loop has a set
        bandwidth and damping (see ``engine.gains.derive_gains``). ``"paper"``: the gains printed in
        the paper (Eq. 35-50), used as printed, with rotor speeds in rad/s.
    rate_bandwidth_rad_s : float or None
        Crossover of the roll/pitch/yaw rate loops; None: ``0.5 / motor_time_constant_s``.
    max_tilt_rad, max_yaw_rate_rad_s, max_rate_rad_s : float
        Limits on the commanded roll and pitch, yaw rate, and roll and pitch rate.
    max_climb_m_s, max_descent_m_s : float
        Vertical speed limits (the paper flew 2 and 2.4 m/s).
    max_accel_m_s2, max_vertical_accel_m_s2 : float
        Slew limits of the commanded horizontal and vertical velocity; estimates taken from
        ArduCopter's defaults WPNAV_ACCEL = 250 cm/s² and WPNAV_ACCEL_Z = 100 cm/s².
    max_angular_accel_rad_s2, max_yaw_accel_rad_s2 : float
        Slew limits of the commanded roll/pitch rate and yaw rate (ArduCopter's
        ATC_ACCEL_R_MAX/ATC_ACCEL_P_MAX and ATC_ACCEL_Y_MAX); estimates for a 5 kg quadrotor
        with 18-inch propellers, whose tuned values are well below the small-copter defaults.
    land_slow_below_m, land_speed_m_s : float
        The last metres of a landing are flown at the landing speed (ArduCopter's defaults
        LAND_ALT_LOW = 10 m and LAND_SPEED = 50 cm/s).
    navigation : {"lookahead", "arducopter", "arducopter_legacy", "px4"}
        How missions are flown (``engine.navigation``): ``"lookahead"`` (default), the
        paper's lookahead waypoint follower; ``"arducopter"``, ArduCopter 4.1+ S-curve
        waypoint navigation; ``"arducopter_legacy"``, the straight-line leash navigation of
        ArduCopter 3.x-4.0 (``engine.nav_legacy``); ``"px4"``, the PX4 multicopter
        trajectory (``engine.nav_px4``).
    wp_jerk_m_s3 : float
        WPNAV_JERK, the S-curve's jerk limit (ArduCopter default 1 m/s³).
    wp_accel_c_m_s2 : float or None
        WPNAV_ACCEL_C, the corner acceleration limit; None: twice ``max_accel_m_s2`` (the
        firmware's default since Copter 4.5).
    input_tc_s : float
        ATC_INPUT_TC, the attitude input time constant that sets the S-curve's snap limit
        (ArduCopter default 0.15 s).
    jerk_auto_m_s3 : float
        PX4's MPC_JERK_AUTO, the jerk limit of its mission trajectory (PX4 default 4 m/s³).
    xy_traj_p : float
        PX4's MPC_XY_TRAJ_P: the share of MPC_ACC_HOR taken as centripetal acceleration for
        the speed through a waypoint (PX4 default 0.5).
    rtl_alt_m, rtl_speed_m_s, rtl_loiter_s : float or None, float or None, float
        The return to the start as a firmware model flies it (RTL): first up to
        ``rtl_alt_m`` above home where lower (ArduCopter RTL_ALT, default 15 m; PX4
        RTL_RETURN_ALT), home at ``rtl_speed_m_s`` (RTL_SPEED; None: the leg's speed, as
        ArduCopter's RTL_SPEED = 0 means WPNAV_SPEED), then ``rtl_loiter_s`` above home
        before the landing (RTL_LOIT_TIME, default 5 s; PX4 RTL_LAND_DELAY). None / 0 (the
        engine's defaults, kept so that existing results do not move): the return flies at
        the last waypoint's altitude and lands at once. A log sets them.
    pos_xy_p : float or None
        PSC_POSXY_P as the ArduCopter 4.x model's track scaler uses it (1/s): the S-curve
        reference waits for a vehicle that lags more than about 0.05 x speed / ``pos_xy_p``
        (``engine.core.guidance.reference_clock``). None (default): the kernel's own
        position gain, the gain of the loop that leaves the error the scaler reads (the
        firmware pairs the formula with its own PSC_POSXY_P); 0: the reference runs on the
        clock.
    accel_feedforward : bool
        The ArduCopter 4.x model feeds the S-curve's acceleration forward into the
        position controller, as ``AC_PosControl::set_pos_vel_accel`` does (default True);
        False: velocity feed-forward only (the engine before issue 17's track scaler).
    """

    gains: Literal["derived", "paper"] = "derived"
    rate_bandwidth_rad_s: float | None = None
    max_tilt_rad: float = math.radians(15.0)
    max_yaw_rate_rad_s: float = math.radians(90.0)
    max_rate_rad_s: float = math.radians(120.0)
    max_climb_m_s: float = 2.0
    max_descent_m_s: float = 2.4
    max_accel_m_s2: float = 2.5
    max_vertical_accel_m_s2: float = 1.0
    max_angular_accel_rad_s2: float = 6.0
    max_yaw_accel_rad_s2: float = 1.5
    land_slow_below_m: float = 10.0
    land_speed_m_s: float = 0.5
    navigation: Literal["lookahead", "arducopter", "arducopter_legacy", "px4"] = "lookahead"
    wp_jerk_m_s3: float = 1.0
    wp_accel_c_m_s2: float | None = None
    input_tc_s: float = 0.15
    jerk_auto_m_s3: float = 4.0
    xy_traj_p: float = 0.5
    rtl_alt_m: float | None = None
    rtl_speed_m_s: float | None = None
    rtl_loiter_s: float = 0.0
    pos_xy_p: float | None = None
    accel_feedforward: bool = True

    def __post_init__(self) -> None:
        if self.navigation not in NAVIGATION_MODELS:
            raise InvalidParameterError("autopilot.navigation", "must be one of "
                                        + ", ".join(repr(m) for m in NAVIGATION_MODELS))
        _check_range("autopilot.wp_jerk_m_s3", self.wp_jerk_m_s3, 0.05, 50.0)
        if self.wp_accel_c_m_s2 is not None:
            _check_range("autopilot.wp_accel_c_m_s2", self.wp_accel_c_m_s2, 0.1, 40.0)
        _check_range("autopilot.input_tc_s", self.input_tc_s, 0.0, 1.0)
        _check_range("autopilot.jerk_auto_m_s3", self.jerk_auto_m_s3, 0.5, 500.0)
        _check_range("autopilot.xy_traj_p", self.xy_traj_p, 0.01, 1.0)
        if self.rtl_alt_m is not None:
            _check_range("autopilot.rtl_alt_m", self.rtl_alt_m, 0.0, 5000.0)
        if self.rtl_speed_m_s is not None:
            _check_range("autopilot.rtl_speed_m_s", self.rtl_speed_m_s, 0.1, 50.0)
        _check_range("autopilot.rtl_loiter_s", self.rtl_loiter_s, 0.0, 3600.0)
        if not isinstance(self.accel_feedforward, bool):
            raise InvalidParameterError("autopilot.accel_feedforward", "must be true or false")
        if self.pos_xy_p is not None:
            _check_range("autopilot.pos_xy_p", self.pos_xy_p, 0.0, 20.0)
        if self.gains not in ("derived", "paper"):
            raise InvalidParameterError("autopilot.gains", "must be 'derived' or 'paper'")
        if self.rate_bandwidth_rad_s is not None:
            _check_range("autopilot.rate_bandwidth_rad_s", self.rate_bandwidth_rad_s, 0.5, 100.0)
        _check_range("autopilot.max_tilt_rad", self.max_tilt_rad, 0.01, math.radians(60))
        _check_range("autopilot.max_yaw_rate_rad_s", self.max_yaw_rate_rad_s, 0.01, 10.0)
        _check_range("autopilot.max_rate_rad_s", self.max_rate_rad_s, 0.05, 20.0)
        _check_range("autopilot.max_climb_m_s", self.max_climb_m_s, 0.1, 20.0)
        _check_range("autopilot.max_descent_m_s", self.max_descent_m_s, 0.1, 20.0)
        _check_range("autopilot.max_accel_m_s2", self.max_accel_m_s2, 0.1, 20.0)
        _check_range("autopilot.max_vertical_accel_m_s2", self.max_vertical_accel_m_s2, 0.1, 20.0)
        _check_range("autopilot.max_angular_accel_rad_s2", self.max_angular_accel_rad_s2, 0.1, 100)
        _check_range("autopilot.max_yaw_accel_rad_s2", self.max_yaw_accel_rad_s2, 0.05, 100)
        _check_range("autopilot.land_slow_below_m", self.land_slow_below_m, 0.0, 100.0)
        _check_range("autopilot.land_speed_m_s", self.land_speed_m_s, 0.1, 5.0)


@dataclass(frozen=True)
class VehicleParams:
    """A quadrotor in X configuration (Jacewicz et al. 2022, §2.2-2.7).

    Rotor 1 front-right and 3 rear-left spin counter-clockwise seen from above, 2 rear-right
    and 4 front-left clockwise. Values are SI; rotor speeds are given in rpm as datasheets do.
    Defaults are those of the M690A preset (``engine.presets.M690A``), where the sources and
    estimates are documented.

    The battery is either given by its Shepherd parameters (``battery_*``) or, with ``battery``,
    as a pack from its chemistry (:class:`engine.chemistry.PackSpec`), which then sets the
    ``battery_*`` fields it covers (:data:`engine.chemistry.PACK_FIELDS`). The defaults of
    those fields are the M690A pack's values (:data:`M690A_PACK`), as plain parameters.
    """

    name: str = "custom"
    mass_kg: float = 4.689
    ixx_kg_m2: float = 0.090
    iyy_kg_m2: float = 0.090
    izz_kg_m2: float = 0.160
    ixy_kg_m2: float = 0.0
    ixz_kg_m2: float = 0.0
    iyz_kg_m2: float = 0.0
    arm_length_m: float = 0.345
    rotor_z_m: float = -0.05
    rotor_radius_m: float = 0.2286
    thrust_coefficient: float = 0.0073
    torque_coefficient: float = 8.452772e-4
    air_density_kg_m3: float = 1.225
    gravity_m_s2: float = 9.80665
    motor_time_constant_s: float = 0.05
    rotor_speed_min_rpm: float = 1200.0
    rotor_speed_max_rpm: float = 6000.0
    rotor_inertia_kg_m2: float = 6e-4
    viscous_loss_n_m_s: float = 1e-5
    motor_torque_constant_n_m_a: float = 0.0239
    efficiency_coefficients: tuple[float, ...] = M690A_EFFICIENCY
    efficiency_floor: float = 0.05
    avionics_power_w: float = 20.0
    fuselage_area_m2: float = 0.08
    fuselage_length_m: float = 0.69
    fuselage_drag_coefficient: float = 1.0
    fuselage_moment_coefficients: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_corrections: bool = True
    correction_max_airspeed_m_s: float = 14.0
    regenerative_braking: bool = False
    battery_e0_v: float = _PACK["battery_e0_v"]
    battery_k_v_ah: float = _PACK["battery_k_v_ah"]
    battery_capacity_ah: float = _PACK["battery_capacity_ah"]
    battery_a_v: float = _PACK["battery_a_v"]
    battery_b_per_ah: float = _PACK["battery_b_per_ah"]
    battery_resistance_ohm: float = _PACK["battery_resistance_ohm"]
    battery_filter_time_constant_s: float = 30.0
    battery_cutoff_v: float = _PACK["battery_cutoff_v"]
    battery: PackSpec | None = None
    autopilot: AutopilotParams = field(default_factory=AutopilotParams)

    def __post_init__(self) -> None:
        if self.battery is not None:
            if not isinstance(self.battery, PackSpec):
                raise InvalidParameterError("battery", "must be a pack (chemistry, cells ...)")
            for name, value in pack_fields(self.battery).items():
                object.__setattr__(self, name, value)
        for name in _FIELD_NAMES:
            value = getattr(self, name)
            is_number = isinstance(value, float | int) and not isinstance(value, bool)
            if is_number and not math.isfinite(value):
                raise InvalidParameterError(name, f"must be a finite number, got {value}")
        for name in ("efficiency_coefficients", "fuselage_moment_coefficients"):
            for i, value in enumerate(getattr(self, name)):
                if not math.isfinite(value):
                    raise InvalidParameterError(f"{name}[{i}]", "must be a finite number")
        if len(self.efficiency_coefficients) != 6:
            raise InvalidParameterError("efficiency_coefficients", "needs six values a0..a5")
        for name, lo, hi in _BOUNDS:
            _check_range(name, getattr(self, name), lo, hi)
        self._check_consistency()

    def _check_consistency(self) -> None:
        # Without products of inertia the eigenvalues are the diagonal, which _BOUNDS keeps
        # positive: numpy.linalg only for a full tensor (a Monte-Carlo validates every run).
        diagonal = self.ixy_kg_m2 == 0.0 and self.ixz_kg_m2 == 0.0 and self.iyz_kg_m2 == 0.0
        if not diagonal and np.any(np.linalg.eigvalsh(self.inertia_tensor()) <= 0.0):
            raise InvalidParameterError("ixx_kg_m2", "the inertia tensor is not positive definite")
        if self.rotor_speed_min_rpm >= self.rotor_speed_max_rpm:
            raise InvalidParameterError("rotor_speed_min_rpm", "must be below rotor_speed_max_rpm")
        hover = self.hover_rotor_speed_rad_s() / RAD_S_PER_RPM
        if hover > 0.9 * self.rotor_speed_max_rpm:
            raise InvalidParameterError(
                "mass_kg",
                f"the rotors would need {hover:.0f} rpm to hover, beyond 90 % of "
                f"rotor_speed_max_rpm ({self.rotor_speed_max_rpm:.0f}): the vehicle cannot fly",
            )
        if hover < 1.1 * self.rotor_speed_min_rpm:
            raise InvalidParameterError(
                "rotor_speed_min_rpm", f"must be well below the hover speed of {hover:.0f} rpm"
            )
        if self.battery_cutoff_v >= self.battery_e0_v:
            raise InvalidParameterError("battery_cutoff_v", "must be below battery_e0_v")

    # --- derived quantities ----------------------------------------------------------------
    def inertia_tensor(self) -> NDArray[np.float64]:
        """Inertia tensor J (kg m²) with the products of inertia, as in Eq. 6."""
        return np.array([
            [self.ixx_kg_m2, -self.ixy_kg_m2, -self.ixz_kg_m2],
            [-self.ixy_kg_m2, self.iyy_kg_m2, -self.iyz_kg_m2],
            [-self.ixz_kg_m2, -self.iyz_kg_m2, self.izz_kg_m2],
        ])  # fmt: skip

    def thrust_constant_n_s2(self) -> float:
        """c_T with T = c_T Ω² (Eq. 18): ρ S_p R_p² k_f = ρ π R_p⁴ k_f."""
        r = self.rotor_radius_m
        return self.air_density_kg_m3 * math.pi * r**4 * self.thrust_coefficient

    def torque_constant_n_m_s2(self) -> float:
        """c_M with M = c_M Ω² (Eq. 19): ρ π R_p⁵ k_m."""
        r = self.rotor_radius_m
        return self.air_density_kg_m3 * math.pi * r**5 * self.torque_coefficient

    def hover_rotor_speed_rad_s(self) -> float:
        """Rotor speed (rad/s) at which four rotors carry the weight in still air."""
        return math.sqrt(self.mass_kg * self.gravity_m_s2 / (4.0 * self.thrust_constant_n_s2()))

    def battery_floor_v(self) -> float:
        """No-load voltage (V) at which the pack model is held once flown past its end: the
        higher of the cut-off voltage and half of E0 (a floor, not a physical value)."""
        return max(self.battery_cutoff_v, 0.5 * self.battery_e0_v)

    def to_array(self, *, soc0: float = 1.0, battery_ends_flight: bool = True
                 ) -> NDArray[np.float64]:  # fmt: skip
        """Pack into the kernel's parameter vector, the pack starting at ``soc0`` (0-1).

        ``battery_ends_flight=False``: the cut-off, an exhausted charge or a power demand beyond
        the pack's maximum do not end the flight; the no-load voltage is held at
        :meth:`battery_floor_v` instead of falling without bound.
        """
        vp = np.zeros(L.NV)
        vp[L.V_MASS], vp[L.V_G] = self.mass_kg, self.gravity_m_s2
        vp[L.V_IXX], vp[L.V_IYY], vp[L.V_IZZ] = self.ixx_kg_m2, self.iyy_kg_m2, self.izz_kg_m2
        vp[L.V_IXY], vp[L.V_IXZ], vp[L.V_IYZ] = self.ixy_kg_m2, self.ixz_kg_m2, self.iyz_kg_m2
        vp[L.V_JINV : L.V_JINV + 9] = np.linalg.inv(self.inertia_tensor()).ravel()
        vp[L.V_CT], vp[L.V_CM] = self.thrust_constant_n_s2(), self.torque_constant_n_m_s2()
        vp[L.V_ARM], vp[L.V_ZR] = self.arm_length_m / math.sqrt(2.0), self.rotor_z_m
        vp[L.V_TE] = self.motor_time_constant_s
        vp[L.V_OMEGA_MIN] = self.rotor_speed_min_rpm * RAD_S_PER_RPM
        vp[L.V_OMEGA_MAX] = self.rotor_speed_max_rpm * RAD_S_PER_RPM
        vp[L.V_IZP], vp[L.V_DV] = self.rotor_inertia_kg_m2, self.viscous_loss_n_m_s
        vp[L.V_KT] = self.motor_torque_constant_n_m_a
        vp[L.V_EFF : L.V_EFF + 6] = self.efficiency_coefficients
        vp[L.V_EFF_FLOOR], vp[L.V_P_AVIONICS] = self.efficiency_floor, self.avionics_power_w
        vp[L.V_S_FUS], vp[L.V_D_FUS] = self.fuselage_area_m2, self.fuselage_length_m
        vp[L.V_CD_FUS] = self.fuselage_drag_coefficient
        vp[L.V_CL_FUS : L.V_CN_FUS + 1] = self.fuselage_moment_coefficients
        vp[L.V_RHO] = self.air_density_kg_m3
        vp[L.V_E0], vp[L.V_KPOL], vp[L.V_QAH] = (
            self.battery_e0_v, self.battery_k_v_ah, self.battery_capacity_ah,
        )  # fmt: skip
        vp[L.V_AEXP], vp[L.V_BEXP] = self.battery_a_v, self.battery_b_per_ah
        vp[L.V_RBAT] = self.battery_resistance_ohm
        vp[L.V_TAU_IFILT] = self.battery_filter_time_constant_s
        vp[L.V_CUTOFF_V] = self.battery_cutoff_v
        vp[L.V_IT0_AH] = (1.0 - soc0) * self.battery_capacity_ah
        vp[L.V_CORR_VMAX] = self.correction_max_airspeed_m_s
        vp[L.V_CORR_ON] = 1.0 if self.rotor_corrections else 0.0
        vp[L.V_REGEN] = 1.0 if self.regenerative_braking else 0.0
        vp[L.V_OMEGA_HOVER] = self.hover_rotor_speed_rad_s()
        vp[L.V_BATT_ENDS] = 1.0 if battery_ends_flight else 0.0
        vp[L.V_V0_FLOOR] = -1e300 if battery_ends_flight else self.battery_floor_v()
        for inv, row in ((L.V_INV_MASS, L.V_MASS), (L.V_INV_TE, L.V_TE), (L.V_INV_KT, L.V_KT)):
            vp[inv] = 1.0 / vp[row]
        return vp

    def with_changes(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed (validated again).

        Changing a ``battery_*`` field the pack sets turns the pack into plain Shepherd
        parameters (``battery=None``), the other values kept.
        """
        pack_changed = any(name in PACK_FIELDS for name in changes)
        if self.battery is not None and "battery" not in changes and pack_changed:
            changes = {**changes, "battery": None}
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able mapping of every field."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VehicleParams:
        """Build from :meth:`to_dict` output (unknown keys are refused, naming the key)."""
        known = {f.name for f in fields(cls)}
        for key in data:
            if key not in known:
                raise InvalidParameterError(key, "is not a vehicle parameter")
        values = dict(data)
        pack = values.get("battery")
        if isinstance(pack, dict):
            values["battery"] = pack = _pack_from_dict(pack)
        if isinstance(pack, PackSpec):
            # Shepherd values beside a pack must be the pack's own (a to_dict round trip).
            for name, value in pack_fields(pack).items():
                given = values.pop(name, value)
                if not isinstance(given, int | float) or not math.isclose(given, value,
                                                                           rel_tol=1e-9):
                    raise InvalidParameterError(
                        name, "is set by 'battery' (a pack from its chemistry): give one or the "
                        "other",
                    )  # fmt: skip
        if isinstance(values.get("autopilot"), dict):
            values["autopilot"] = AutopilotParams(**values["autopilot"])
        for key in ("efficiency_coefficients", "fuselage_moment_coefficients"):
            if key in values:
                values[key] = tuple(float(x) for x in values[key])
        return cls(**values)


#: The fields' names, in order (``__post_init__`` checks each; ``fields()`` per call is slow).
_FIELD_NAMES = tuple(f.name for f in fields(VehicleParams))


def _pack_from_dict(data: dict[str, Any]) -> PackSpec:
    known = {f.name for f in fields(PackSpec)}
    for key in data:
        if key not in known:
            raise InvalidParameterError(f"battery.{key}", "is not a pack parameter")
    if "chemistry" not in data or "cells_series" not in data:
        missing = "chemistry" if "chemistry" not in data else "cells_series"
        raise InvalidParameterError(f"battery.{missing}", "is required")
    return PackSpec(**data)


def _check_range(name: str, value: float, lo: float, hi: float) -> None:
    if not math.isfinite(value):
        raise InvalidParameterError(name, f"must be a finite number, got {value}")
    if not lo <= value <= hi:
        raise InvalidParameterError(name, f"must be between {lo:g} and {hi:g}, got {value:g}")


#: Physically sensible ranges; a value outside is refused with the field's name.
_BOUNDS = (
    ("mass_kg", 0.05, 200.0),
    ("ixx_kg_m2", 1e-6, 100.0),
    ("iyy_kg_m2", 1e-6, 100.0),
    ("izz_kg_m2", 1e-6, 100.0),
    ("ixy_kg_m2", -100.0, 100.0),
    ("ixz_kg_m2", -100.0, 100.0),
    ("iyz_kg_m2", -100.0, 100.0),
    ("arm_length_m", 0.02, 5.0),
    ("rotor_z_m", -1.0, 1.0),
    ("rotor_radius_m", 0.01, 2.0),
    ("thrust_coefficient", 1e-5, 1.0),
    ("torque_coefficient", 1e-7, 1.0),
    ("air_density_kg_m3", 0.3, 1.5),
    ("gravity_m_s2", 9.0, 10.5),
    ("motor_time_constant_s", 0.005, 1.0),
    ("rotor_speed_min_rpm", 0.0, 1e5),
    ("rotor_speed_max_rpm", 100.0, 1e5),
    ("rotor_inertia_kg_m2", 0.0, 1.0),
    ("viscous_loss_n_m_s", 0.0, 1.0),
    ("motor_torque_constant_n_m_a", 1e-4, 10.0),
    ("efficiency_floor", 0.01, 1.0),
    ("avionics_power_w", 0.0, 5000.0),
    ("fuselage_area_m2", 0.0, 10.0),
    ("fuselage_length_m", 0.0, 10.0),
    ("fuselage_drag_coefficient", 0.0, 5.0),
    ("correction_max_airspeed_m_s", 0.0, 50.0),
    ("battery_e0_v", 1.0, 1000.0),
    ("battery_k_v_ah", 0.0, 10.0),
    ("battery_capacity_ah", 0.01, 1000.0),
    ("battery_a_v", 0.0, 100.0),
    ("battery_b_per_ah", 0.0, 1e4),
    ("battery_resistance_ohm", 0.0, 10.0),
    ("battery_filter_time_constant_s", 0.1, 1e4),
    ("battery_cutoff_v", 0.0, 1000.0),
)
