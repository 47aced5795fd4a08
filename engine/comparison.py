"""Measured against predicted series: common time base, RMSE and Theil's inequality coefficient.

Pure numpy; the flight-log validation (``app.flightlogs``) resamples logged and simulated
channels onto one time base with :func:`interpolate` and scores them with :func:`rmse` and
:func:`theil_inequality`, as the paper's Table 6 does.

References
----------
Jacewicz et al., Energies 2022, 15, 7136, §3.3-3.4 and Eq. 63 (Theil's inequality coefficient).
Eq. 63 itself is not in the excerpt we hold (``shared/model/paper-excerpt.md`` stops at §3.1);
:func:`theil_inequality` is Theil's U1, the form used for simulation validation (Kheir and
Holmes 1978; Murray-Smith 1998), which gives the values Table 6 implies: 0 for a perfect
prediction, 1 for a prediction of the opposite sign or one that is zero throughout.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "align_angle_rad",
    "cumulative_trapezoid",
    "interpolate",
    "rmse",
    "theil_inequality",
    "wrap_angle_rad",
]

FloatArray = NDArray[np.float64]


def _pairs(measured: ArrayLike, predicted: ArrayLike) -> tuple[FloatArray, FloatArray]:
    m = np.asarray(measured, dtype=np.float64).ravel()
    p = np.asarray(predicted, dtype=np.float64).ravel()
    if m.shape != p.shape:
        raise ValueError(f"measured and predicted differ in length: {m.size} and {p.size}")
    both = np.isfinite(m) & np.isfinite(p)
    return m[both], p[both]


def rmse(measured: ArrayLike, predicted: ArrayLike) -> float:
    """Root-mean-square error over the samples where both series are finite.

    Parameters
    ----------
    measured, predicted : array_like(float, ndim=1)
        Samples on the same time base (same length).

    Returns
    -------
    float
        ``sqrt(mean((predicted - measured)^2))``, in the unit of the series; NaN when no
        sample pair is finite.
    """
    m, p = _pairs(measured, predicted)
    if m.size == 0:
        return math.nan
    return float(np.sqrt(np.mean((p - m) ** 2)))


def theil_inequality(measured: ArrayLike, predicted: ArrayLike) -> float:
    """Theil's inequality coefficient (U1), Eq. 63 of the paper.

    .. math::

        TIC = \\frac{\\sqrt{\\frac{1}{n}\\sum (y_p - y_m)^2}}
                    {\\sqrt{\\frac{1}{n}\\sum y_p^2} + \\sqrt{\\frac{1}{n}\\sum y_m^2}}

    Parameters
    ----------
    measured, predicted : array_like(float, ndim=1)
        Samples on the same time base; pairs with a non-finite value are skipped.

    Returns
    -------
    float
        In [0, 1]: 0 for identical series, 1 when one is the negative of the other or one is
        zero throughout. 0 when both are zero throughout; NaN when no sample pair is finite.
    """
    m, p = _pairs(measured, predicted)
    if m.size == 0:
        return math.nan
    # TIC does not depend on the scale: divided by the largest magnitude first, the squares
    # neither underflow (a series of 1e-161 would square to zero and read as identical to
    # zeros) nor overflow.
    scale = max(float(np.max(np.abs(m))), float(np.max(np.abs(p))))
    if scale == 0.0:
        return 0.0
    m, p = m / scale, p / scale
    den = math.sqrt(float(np.mean(p**2))) + math.sqrt(float(np.mean(m**2)))
    return float(np.sqrt(np.mean((p - m) ** 2)) / den)


def interpolate(time_s: ArrayLike, values: ArrayLike, at_s: ArrayLike) -> FloatArray:
    """Linear interpolation of a sampled series at new times, NaN outside its span.

    Parameters
    ----------
    time_s : array_like(float, ndim=1), shape (n,)
        Sample times (s), ascending; repeated times keep the first sample.
    values : array_like(float), shape (n,) or (n, k)
        Samples; non-finite ones are left out (per column) before interpolating.
    at_s : array_like(float, ndim=1), shape (m,)
        Times to evaluate at (s).

    Returns
    -------
    ndarray(float), shape (m,) or (m, k)
        Interpolated values; NaN before the first or after the last finite sample.
    """
    t = np.asarray(time_s, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    at = np.asarray(at_s, dtype=np.float64)
    column = y.ndim == 1
    y2 = y.reshape(t.size, -1)
    out = np.full((at.size, y2.shape[1]), np.nan)
    for j in range(y2.shape[1]):
        ok = np.isfinite(t) & np.isfinite(y2[:, j])
        tj, yj = t[ok], y2[ok, j]
        if tj.size == 0:
            continue
        tj, first = np.unique(tj, return_index=True)
        yj = yj[first]
        inside = (at >= tj[0]) & (at <= tj[-1])
        out[inside, j] = np.interp(at[inside], tj, yj)
    return out[:, 0] if column else out


def wrap_angle_rad(angle_rad: ArrayLike) -> FloatArray:
    """Angles wrapped to [-pi, pi)."""
    a = np.asarray(angle_rad, dtype=np.float64)
    return np.asarray((a + np.pi) % (2.0 * np.pi) - np.pi, dtype=np.float64)


def align_angle_rad(reference_rad: ArrayLike, angle_rad: ArrayLike) -> FloatArray:
    """``angle_rad`` shifted by whole turns to lie within half a turn of ``reference_rad``.

    Used for yaw: a predicted heading of 179° against a measured -179° is 2° off, not 358°.
    """
    ref = np.asarray(reference_rad, dtype=np.float64)
    return ref + wrap_angle_rad(np.asarray(angle_rad, dtype=np.float64) - ref)


def cumulative_trapezoid(time_s: ArrayLike, values: ArrayLike) -> FloatArray:
    """Running trapezoidal integral, starting at 0; a non-finite sample adds nothing.

    Parameters
    ----------
    time_s : array_like(float, ndim=1), shape (n,)
        Sample times (s), ascending.
    values : array_like(float, ndim=1), shape (n,)
        Integrand (e.g. power in W, giving energy in J).

    Returns
    -------
    ndarray(float, ndim=1), shape (n,)
        The integral up to each sample; intervals with a non-finite end contribute 0.
    """
    t = np.asarray(time_s, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0)
    steps = 0.5 * (y[1:] + y[:-1]) * np.diff(t)
    steps = np.where(np.isfinite(steps), steps, 0.0)
    return np.concatenate([[0.0], np.cumsum(steps)])
