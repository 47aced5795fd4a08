"""Wind: uniform mean wind (Eq. 24) plus Dryden turbulence, MIL-F-8785C low altitude (Eq. 25-31).

The turbulence is generated before the flight on its own time grid, from seeded white noise
passed in (the kernel itself draws no random numbers), and interpolated by the flight kernel.
Each component is the exact discretisation of its Dryden filter: with the filter's stationary
covariance P (continuous Lyapunov equation) and transition matrix A_d = exp(A dt), the noise
covariance is Q_d = P - A_d P A_dᵀ, so the sampled process has variance σ² whatever the step.

The standard transfer functions (the paper's Eq. 25-27 have misprints)::

    H_u = σ_u sqrt(2 L_u/(π V)) / (1 + (L_u/V) s)
    H_v = σ_v sqrt(L_v/(π V)) (1 + (√3 L_v/V) s) / (1 + (L_v/V) s)²   (H_w alike, with L_w)

References
----------
MIL-F-8785C (1980) §3.7; MIL-HDBK-1797 (1997) Table 4.9-1 (low-altitude scales and
intensities, h and lengths in feet).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from engine._jit import njit

FT_PER_M = 1.0 / 0.3048


def dryden_scales(
    altitude_m: float, wind20_m_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Scale lengths (m) and intensities (m/s) of the u, v, w components at low altitude.

    Parameters
    ----------
    altitude_m : float
        Height above ground (m); clamped to at least 10 ft as the specification requires.
    wind20_m_s : float
        Mean wind speed at 20 ft (6 m) (m/s).
    """
    h_ft = max(altitude_m * FT_PER_M, 10.0)
    denom = 0.177 + 0.000823 * h_ft
    l_uv_ft = h_ft / denom**1.2
    lengths_m = np.array([l_uv_ft, l_uv_ft, h_ft]) / FT_PER_M
    sigma_w = 0.1 * wind20_m_s
    sigma_uv = sigma_w / denom**0.4
    return lengths_m, np.array([sigma_uv, sigma_uv, sigma_w])


def dryden_filters(
    lengths_m: NDArray[np.float64],
    sigmas_m_s: NDArray[np.float64],
    airspeed_m_s: float,
    dt_s: float,
) -> tuple[NDArray[np.float64], ...]:
    """Exact discrete filters for the three components.

    Returns
    -------
    ad : ndarray(float, ndim=3), shape (3, 2, 2)
        Transition matrices.
    ld : ndarray(float, ndim=3), shape (3, 2, 2)
        Cholesky factors of the per-step noise covariance.
    c : ndarray(float, ndim=2), shape (3, 2)
        Output rows, scaled so the output variance is σ².
    l0 : ndarray(float, ndim=3), shape (3, 2, 2)
        Cholesky factors of the stationary covariance (to start in steady state).
    """
    ad = np.zeros((3, 2, 2))
    ld = np.zeros((3, 2, 2))
    c = np.zeros((3, 2))
    l0 = np.zeros((3, 2, 2))
    for i in range(3):
        tc = lengths_m[i] / airspeed_m_s
        if i == 0:  # first order: an Ornstein-Uhlenbeck process, second state unused
            a = math.exp(-dt_s / tc)
            ad[i, 0, 0] = a
            ld[i, 0, 0] = sigmas_m_s[i] * math.sqrt(1.0 - a * a)
            c[i, 0] = 1.0
            l0[i, 0, 0] = sigmas_m_s[i]
            continue
        lam = -1.0 / tc
        amat = np.array([[0.0, 1.0], [-1.0 / tc**2, -2.0 / tc]])
        bvec = np.array([0.0, 1.0])
        crow = np.array([1.0 / tc**2, math.sqrt(3.0) / tc])
        # Stationary covariance: A P + P Aᵀ + B Bᵀ = 0, for the symmetric P (p11, p12, p22).
        lhs = np.array([
            [2 * amat[0, 0], 2 * amat[0, 1], 0.0],
            [amat[1, 0], amat[0, 0] + amat[1, 1], amat[0, 1]],
            [0.0, 2 * amat[1, 0], 2 * amat[1, 1]],
        ])  # fmt: skip
        rhs = -np.array([bvec[0] ** 2, bvec[0] * bvec[1], bvec[1] ** 2])
        p11, p12, p22 = np.linalg.solve(lhs, rhs)
        pmat = np.array([[p11, p12], [p12, p22]])
        # A has the double eigenvalue -1/T and (A + I/T)² = 0: exp(A dt) in closed form.
        adm = math.exp(lam * dt_s) * (np.eye(2) + (amat - lam * np.eye(2)) * dt_s)
        qd = pmat - adm @ pmat @ adm.T
        qd = 0.5 * (qd + qd.T)
        ad[i] = adm
        ld[i] = _chol2(qd)
        l0[i] = _chol2(pmat)
        c[i] = crow * sigmas_m_s[i] / math.sqrt(crow @ pmat @ crow)
    return ad, ld, c, l0


def _chol2(m: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lower Cholesky factor of a 2x2 positive semi-definite matrix (zero where degenerate)."""
    l11 = math.sqrt(max(m[0, 0], 0.0))
    l21 = m[1, 0] / l11 if l11 > 0.0 else 0.0
    l22 = math.sqrt(max(m[1, 1] - l21 * l21, 0.0))
    return np.array([[l11, 0.0], [l21, l22]])


@njit
def dryden_series(ad: np.ndarray, ld: np.ndarray, c: np.ndarray, l0: np.ndarray,
                  noise: np.ndarray, out: np.ndarray) -> None:  # fmt: skip
    """Filter white noise into turbulence samples.

    Parameters
    ----------
    ad, ld, c, l0 : ndarray
        From :func:`dryden_filters`.
    noise : ndarray(float, ndim=3), shape (3, n + 1, 2)
        Standard normal numbers, one independent stream per component; row 0 draws the
        stationary initial state.
    out : ndarray(float, ndim=2), shape (n, 3)
        Output: longitudinal, lateral and vertical turbulence (m/s).
    """
    n = out.shape[0]
    for i in range(3):
        x0 = l0[i, 0, 0] * noise[i, 0, 0]
        x1 = l0[i, 1, 0] * noise[i, 0, 0] + l0[i, 1, 1] * noise[i, 0, 1]
        for k in range(n):
            out[k, i] = c[i, 0] * x0 + c[i, 1] * x1
            n0, n1 = noise[i, k + 1, 0], noise[i, k + 1, 1]
            y0 = ad[i, 0, 0] * x0 + ad[i, 0, 1] * x1 + ld[i, 0, 0] * n0
            y1 = ad[i, 1, 0] * x0 + ad[i, 1, 1] * x1 + ld[i, 1, 0] * n0 + ld[i, 1, 1] * n1
            x0, x1 = y0, y1


@njit
def body_to_ned(body: np.ndarray, cos_chi: float, sin_chi: float, out: np.ndarray) -> None:
    """Turbulence rows (longitudinal, lateral, vertical) turned to NED by the wind's heading.

    One pass over the samples (numpy's column expressions made five passes and two temporaries
    of the whole series, per run of a Monte-Carlo); the same products and differences.
    """
    for k in range(body.shape[0]):
        b0, b1 = body[k, 0], body[k, 1]
        out[k, 0] = cos_chi * b0 - sin_chi * b1
        out[k, 1] = sin_chi * b0 + cos_chi * b1
        out[k, 2] = body[k, 2]


@njit
def _dryden_start(l0: np.ndarray, stream: np.ndarray, i: int | np.int64) -> tuple[float, float]:
    """Component ``i``'s stationary initial state (:func:`dryden_series`) from its noise
    ``stream`` (n + 1, 2)."""
    return (l0[i, 0, 0] * stream[0, 0],
            l0[i, 1, 0] * stream[0, 0] + l0[i, 1, 1] * stream[0, 1])  # fmt: skip


@njit
def _dryden_step(ad: np.ndarray, ld: np.ndarray, stream: np.ndarray, i: int | np.int64, k: int,
                 x0: float, x1: float) -> tuple[float, float]:  # fmt: skip
    """Component ``i``'s filter state after sample ``k`` (:func:`dryden_series`)."""
    n0, n1 = stream[k + 1, 0], stream[k + 1, 1]
    return (ad[i, 0, 0] * x0 + ad[i, 0, 1] * x1 + ld[i, 0, 0] * n0,
            ad[i, 1, 0] * x0 + ad[i, 1, 1] * x1 + ld[i, 1, 0] * n0 + ld[i, 1, 1] * n1)  # fmt: skip


@njit
def dryden_ned(ad: np.ndarray, ld: np.ndarray, c: np.ndarray, l0: np.ndarray,
               noise: np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray], cos_chi: float,
               sin_chi: float, out: np.ndarray) -> None:  # fmt: skip
    """:func:`dryden_series` and :func:`body_to_ned` in one pass: turbulence samples in NED.

    The same products and sums in the same order (bit for bit the two calls: a test checks),
    without the body-frame series in between: the three components' filters advance together,
    sample by sample, their states in scalars (registers), so that their three independent
    recurrences overlap (1.9 -> 0.7 ms for the long survey's 115 152 samples: ``python
    tests/benchmarks/bench_montecarlo.py --turbulence``), and each sample is written once, to
    its row of ``out`` (n, 3) (which may be a view into a larger array).

    ``noise``: the three streams, as one array (3, >= n + 1, 2) or as a tuple of three
    arrays (>= n + 1, 2) (``engine.turbulence.draw_streams``: each stream as drawn, without
    stacking them into one array).
    """
    # The components' indices as int64: a literal 0, 1, 2 is typed Literal[int] and compiles
    # each helper once per value (issue 15).
    lon, lat, ver = np.int64(0), np.int64(1), np.int64(2)
    nu, nv, nw = noise[0], noise[1], noise[2]
    u0, u1 = _dryden_start(l0, nu, lon)
    v0, v1 = _dryden_start(l0, nv, lat)
    w0, w1 = _dryden_start(l0, nw, ver)
    for k in range(out.shape[0]):
        bu = c[0, 0] * u0 + c[0, 1] * u1
        bv = c[1, 0] * v0 + c[1, 1] * v1
        out[k, 0] = cos_chi * bu - sin_chi * bv
        out[k, 1] = sin_chi * bu + cos_chi * bv
        out[k, 2] = c[2, 0] * w0 + c[2, 1] * w1
        u0, u1 = _dryden_step(ad, ld, nu, lon, k, u0, u1)
        v0, v1 = _dryden_step(ad, ld, nv, lat, k, v0, v1)
        w0, w1 = _dryden_step(ad, ld, nw, ver, k, w0, w1)
