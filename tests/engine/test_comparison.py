"""RMSE, Theil's inequality coefficient (Eq. 63) and the time-base helpers, on known values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from engine.comparison import (
    align_angle_rad,
    cumulative_trapezoid,
    interpolate,
    rmse,
    theil_inequality,
    wrap_angle_rad,
)

SERIES = np.array([1.0, -2.0, 3.5, 0.25, 7.0])


def test_tic_of_identical_series_is_zero():
    assert theil_inequality(SERIES, SERIES) == 0.0
    assert rmse(SERIES, SERIES) == 0.0


def test_tic_of_opposite_series_is_one():
    assert theil_inequality(SERIES, -SERIES) == pytest.approx(1.0, abs=1e-15)


def test_tic_of_a_zero_prediction_is_one():
    assert theil_inequality(SERIES, np.zeros_like(SERIES)) == pytest.approx(1.0)
    assert theil_inequality(np.zeros(3), np.zeros(3)) == 0.0


def test_rmse_and_tic_by_hand():
    measured, predicted = np.array([0.0, 0.0]), np.array([3.0, 4.0])
    assert rmse(measured, predicted) == pytest.approx(math.sqrt(12.5))
    # measured all zero: TIC = rmse / (rms(predicted) + 0) = 1
    assert theil_inequality(measured, predicted) == pytest.approx(1.0)
    m, p = np.array([1.0, 2.0, 3.0]), np.array([1.0, 2.0, 4.0])
    expected = math.sqrt(1 / 3) / (math.sqrt(21 / 3) + math.sqrt(14 / 3))
    assert theil_inequality(m, p) == pytest.approx(expected)


def test_a_constant_offset_scores_as_expected():
    m = np.full(10, 10.0)
    assert rmse(m, m + 1.0) == pytest.approx(1.0)
    assert theil_inequality(m, m + 1.0) == pytest.approx(1.0 / 21.0)


def test_non_finite_pairs_are_skipped_and_none_left_is_nan():
    m = np.array([1.0, np.nan, 3.0, 4.0])
    p = np.array([1.0, 2.0, np.inf, 5.0])
    assert rmse(m, p) == pytest.approx(math.sqrt(0.5))
    assert math.isnan(rmse([np.nan], [1.0]))
    assert math.isnan(theil_inequality([], []))
    with pytest.raises(ValueError, match="differ in length"):
        rmse([1.0, 2.0], [1.0])


@settings(deadline=None, max_examples=60)
@given(
    st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30),
    st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30),
    st.floats(0.01, 100.0),
)
@example([0.0], [1.1963913417657574e-161], 0.125)  # squares below the smallest double
@example([1e200, -3e200], [2e200, 1e200], 50.0)  # squares above the largest
def test_tic_is_bounded_symmetric_and_scale_free(a, b, scale):
    n = min(len(a), len(b))
    m, p = np.array(a[:n]), np.array(b[:n])
    tic = theil_inequality(m, p)
    assert 0.0 <= tic <= 1.0 + 1e-12
    assert theil_inequality(p, m) == pytest.approx(tic)
    assert theil_inequality(scale * m, scale * p) == pytest.approx(tic, abs=1e-9)


def test_interpolate_is_linear_inside_nan_outside_and_skips_nan_samples():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    y = np.array([0.0, 10.0, np.nan, 30.0])
    out = interpolate(t, y, [-0.5, 0.5, 2.0, 3.0, 3.5])
    np.testing.assert_allclose(out[1:4], [5.0, 20.0, 30.0])
    assert np.isnan(out[0]) and np.isnan(out[4])
    two = interpolate(t, np.column_stack([t, 2 * t]), [1.5])
    np.testing.assert_allclose(two, [[1.5, 3.0]])


def test_yaw_is_compared_the_short_way_round():
    measured = np.radians([179.0, -179.0, 540.0])
    predicted = np.radians([-179.0, 179.0, 180.0])
    aligned = align_angle_rad(measured, predicted)
    np.testing.assert_allclose(np.degrees(aligned - measured), [2.0, -2.0, 0.0], atol=1e-9)
    assert wrap_angle_rad(np.radians(190.0)) == pytest.approx(np.radians(-170.0))


def test_cumulative_trapezoid_of_constant_power_and_a_gap():
    t = np.array([0.0, 1.0, 2.0, 4.0])
    np.testing.assert_allclose(cumulative_trapezoid(t, np.full(4, 100.0)), [0, 100, 200, 400])
    gap = cumulative_trapezoid(t, np.array([100.0, np.nan, 100.0, 100.0]))
    np.testing.assert_allclose(gap, [0, 0, 0, 200])
