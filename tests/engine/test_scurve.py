"""A rest-to-rest S-curve leg sized in closed form (engine.scurve.leg_profile), as
``SCurve::add_segments`` sizes it with ``SCurve::calculate_path`` (ArduPilot
``libraries/AP_Math/SCurve.cpp``), against the bisection the engine used before (kept here as
the test's reference only)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.scurve import Profile, leg_profile, speed_change

#: The jerk pulse lasts tj = J pi / (2 S) = 0.3 s with the defaults (ATC_INPUT_TC 0.15 s).
TJ = 0.3


def _snap(jerk: float) -> float:
    return jerk * math.pi / (2.0 * TJ)


def _bisection_phase(dv: float, accel: float, jerk: float) -> tuple[float, float, float, float]:
    """The engine's former speed change from rest to ``dv`` (peak jerk, pulse, constant-jerk
    and constant-acceleration times): one pulse shortened at the same snap where it would
    overshoot the acceleration or the speed change, else jerk-limited or
    acceleration-limited."""
    if min(accel, dv / (2.0 * TJ)) < jerk * TJ:
        short = min(TJ, (dv * TJ / (2.0 * jerk)) ** (1.0 / 3.0), math.sqrt(accel * TJ / jerk))
        jm = jerk * short / TJ
        return jm, short, 0.0, max(0.0, dv / (jm * short) - 2.0 * short)
    u_max = accel / jerk
    if accel * (u_max + TJ) >= dv:
        u = 0.5 * (-TJ + math.sqrt(TJ * TJ + 4.0 * dv / jerk))
        return jerk, TJ, u - TJ, 0.0
    return jerk, TJ, u_max - TJ, dv / accel - (u_max + TJ)


def _bisection_leg(length: float, speed: float, accel: float, jerk: float) -> tuple[float, float]:
    """Peak speed and duration of the rest-to-rest leg by the former bisection: the peak
    speed whose acceleration and deceleration, ``vp * phase_time(vp)`` long, fill the leg
    (80 halvings), then the constant speed over what is left."""

    def phase_time(v: float) -> float:
        _, tj, t2, t4 = _bisection_phase(v, accel, jerk)
        return 2.0 * (2.0 * tj + t2) + t4

    vp = speed
    if vp * phase_time(vp) > length:
        lo, hi = 0.0, vp
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if mid * phase_time(mid) > length else (mid, hi)
        vp = lo
    t = phase_time(vp)
    return vp, 2.0 * t + max(0.0, (length - vp * t) / vp)


#: One leg per regime of calculate_path from rest over half the leg: (length, speed,
#: WPNAV_ACCEL, WPNAV_JERK, what binds).
REGIMES = [
    (10.0, 5.0, 2.5, 1.0, "length: A lowered (the length's cubic), no constant acceleration"),
    (40.0, 10.0, 1.0, 1.0, "length: at WPNAV_ACCEL, constant acceleration (the quadratic)"),
    (0.05, 5.0, 2.5, 1.0, "length: one pulse pair, the pulse shortened (L pi / (8 S))^(1/4)"),
    (20.0, 5.0, 0.2, 1.0, "length: pulse shortened by WPNAV_ACCEL, constant acceleration"),
    (14.58333, 5.0, 2.5, 1.0, "length: the long survey's short leg"),
    (100.0, 5.0, 2.5, 1.0, "speed: jerk-limited"),
    (200.0, 10.0, 1.0, 1.0, "speed: at WPNAV_ACCEL"),
    (20.0, 0.1, 2.5, 1.0, "speed: one pulse pair, the pulse shortened (Vm pi / (4 S))^(1/3)"),
]


def _end(p: Profile) -> tuple[float, float, float]:
    a, v, s = p.at(np.array([p.duration_s]))
    return float(a[0]), float(v[0]), float(s[0])


@pytest.mark.parametrize(("length", "speed", "accel", "jerk", "case"), REGIMES)
def test_rest_to_rest_leg_fills_its_length_in_closed_form(length: float, speed: float,
                                                          accel: float, jerk: float,
                                                          case: str) -> None:  # fmt: skip
    """The closed-form leg ends at the leg's length to 1e-9 m at rest, stays within the
    speed and WPNAV_ACCEL, and is the bisection's leg: the same peak speed and duration to
    1e-9 (80 halvings resolve the peak to the last bits; 1e-9 is far above that and below
    any figure)."""
    p = leg_profile(length, speed, accel, jerk, _snap(jerk))
    a_end, v_end, s_end = _end(p)
    assert s_end == pytest.approx(length, abs=1e-9)
    assert v_end == pytest.approx(0.0, abs=1e-9) and a_end == pytest.approx(0.0, abs=1e-9)
    a, v, s = p.at(np.linspace(0.0, p.duration_s, 20001))
    assert np.all(np.diff(s) >= -1e-12)
    assert v.max() <= speed * (1 + 1e-12) and np.abs(a).max() <= accel * (1 + 1e-9)
    vp, duration = _bisection_leg(length, speed, accel, jerk)
    assert p.speed_m_s == pytest.approx(vp, rel=1e-9, abs=1e-12)
    assert p.duration_s == pytest.approx(duration, rel=1e-9, abs=1e-12)
    if case.startswith("length"):
        # Cut by the length: no constant speed, each half covers half the leg exactly.
        assert p.decel_start_s == pytest.approx(p.accel_end_s, abs=1e-9)
        assert float(p.at(p.accel_end_s)[2]) == pytest.approx(0.5 * length, abs=1e-9)
        assert p.speed_m_s < speed
    else:
        assert p.speed_m_s == speed and p.decel_start_s > p.accel_end_s


def test_the_acceleration_is_calculate_path_from_rest_over_half_the_leg() -> None:
    """SCurve::add_segments(L) calls calculate_path(Sm, Jm, 0, Am, Vm, L / 2): the profile's
    first segments are that speed change (its pulse, constant-jerk and constant-acceleration
    times), and the branch that binds is the firmware's (here the length's cubic: the pulse
    at full length, a constant-jerk stretch, no constant acceleration)."""
    length, speed, accel, jerk = 10.0, 5.0, 2.5, 1.0
    jm, tj, t2, t4 = speed_change(0.0, speed, 0.5 * length, accel, jerk, _snap(jerk))
    assert tj == pytest.approx(TJ) and t2 > 0.0 and t4 == 0.0 and jm == jerk
    p = leg_profile(length, speed, accel, jerk, _snap(jerk))
    assert p.dur[:3] == pytest.approx([tj, t2, tj], abs=1e-15)
    # The cubic's root: 2 v0 R + J (R - tj) R^2 = L / 2 with v0 = 0, R = 2 tj + t2.
    ramp = 2.0 * tj + t2
    assert jerk * (ramp - tj) * ramp**2 == pytest.approx(0.5 * length, rel=1e-10)


def test_a_zero_length_leg_takes_no_time() -> None:
    """The firmware leaves a zero-length track empty (``calculate_track``): no segments."""
    p = leg_profile(0.0, 5.0, 2.5, 1.0, _snap(1.0))
    assert p.duration_s == 0.0 and p.speed_m_s == 0.0
