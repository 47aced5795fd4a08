"""Dryden turbulence: intensities, spectra (through the autocorrelation) and dt independence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from engine.api import WindSpec
from engine.core.wind import dryden_filters, dryden_scales, dryden_series


def _series(lengths, sigmas, airspeed, dt, n, seed=1):
    ad, ld, c, l0 = dryden_filters(lengths, sigmas, airspeed, dt)
    noise = np.random.RandomState(seed).standard_normal((3, n + 1, 2))
    out = np.empty((n, 3))
    dryden_series(ad, ld, c, l0, noise, out)
    return out


def _autocorr(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x)) if lag else 1.0


def test_scales_follow_mil_f_8785c_low_altitude() -> None:
    lengths, sigmas = dryden_scales(30.0, 7.0)
    h_ft = 30.0 / 0.3048
    assert lengths[2] == pytest.approx(30.0)  # L_w = h
    assert lengths[0] == pytest.approx(h_ft / (0.177 + 0.000823 * h_ft) ** 1.2 * 0.3048)
    assert sigmas[2] == pytest.approx(0.7)  # sigma_w = 0.1 W20
    assert sigmas[0] == pytest.approx(0.7 / (0.177 + 0.000823 * h_ft) ** 0.4)
    low, _ = dryden_scales(0.5, 7.0)  # clamped to 10 ft
    assert low[2] == pytest.approx(10 * 0.3048)


@pytest.mark.parametrize("dt", [0.01, 0.1])
def test_variance_matches_sigma_whatever_the_step(dt: float) -> None:
    lengths, sigmas = np.array([20.0, 20.0, 10.0]), np.array([1.5, 1.5, 0.8])
    n = int(4000 / dt)  # 4000 s, ~1000 correlation times
    out = _series(lengths, sigmas, 10.0, dt, n)
    np.testing.assert_allclose(out.std(axis=0), sigmas, rtol=0.06)
    np.testing.assert_allclose(out.mean(axis=0), 0.0, atol=0.15)


def test_autocorrelation_matches_the_dryden_spectrum() -> None:
    """The Dryden PSDs correspond to R_u = e^{-Vτ/L} and R_v = (1 - Vτ/2L) e^{-Vτ/L}."""
    length, v, dt = 10.0, 10.0, 0.05
    out = _series(np.array([length] * 3), np.ones(3), v, dt, 400_000, seed=7)
    for lag_s in (0.25, 1.0, 2.0):
        lag = round(lag_s / dt)
        x = v * lag_s / length
        assert _autocorr(out[:, 0], lag) == pytest.approx(math.exp(-x), abs=0.03)
        expected_v = (1 - x / 2) * math.exp(-x)
        assert _autocorr(out[:, 1], lag) == pytest.approx(expected_v, abs=0.03)
        assert _autocorr(out[:, 2], lag) == pytest.approx(expected_v, abs=0.03)


def test_seeded_streams_repeat_and_differ() -> None:
    lengths, sigmas = np.array([20.0, 20.0, 10.0]), np.ones(3)
    a = _series(lengths, sigmas, 10.0, 0.02, 1000, seed=3)
    b = _series(lengths, sigmas, 10.0, 0.02, 1000, seed=3)
    c = _series(lengths, sigmas, 10.0, 0.02, 1000, seed=4)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_mean_wind_blows_from_its_azimuth() -> None:
    np.testing.assert_allclose(WindSpec(5.0, 0.0).mean_ned_m_s(), [-5.0, 0.0, 0.0], atol=1e-12)
    east = WindSpec(5.0, math.radians(90)).mean_ned_m_s()  # from the east: blows west
    np.testing.assert_allclose(east, [0.0, -5.0, 0.0], atol=1e-12)
