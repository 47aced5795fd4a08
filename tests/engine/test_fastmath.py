"""The polynomial sin, cos and exp of the vectorised kernels against libm."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from engine._jit import njit
from engine.core.fastmath import (
    _ROUND_MAGIC,
    HAS_FMA,
    NEAR_ZERO,
    _fma_llvm,
    _fma_plain,
    _scale_by_magic,
    exp_neg,
    fma,
    sincos,
    sincos_near_zero,
)


@settings(deadline=None, max_examples=300)
@given(st.floats(min_value=-1e4, max_value=1e4, allow_nan=False))
def test_sincos_matches_libm(x: float) -> None:
    s, c = sincos(x)
    # Absolute error: the reduction by pi/2 loses about |x| * 1e-21 on top of an ulp.
    assert abs(s - math.sin(x)) <= 4.5e-16 + abs(x) * 1e-19
    assert abs(c - math.cos(x)) <= 4.5e-16 + abs(x) * 1e-19


def test_sincos_at_the_quadrant_edges() -> None:
    for k in range(-8, 9):
        for x in (k * math.pi / 4, k * math.pi / 2, k * math.pi / 2 + 1e-12):
            s, c = sincos(x)
            assert abs(s - math.sin(x)) < 5e-16 and abs(c - math.cos(x)) < 5e-16


def _bits(pair: tuple[float, float]) -> tuple[int, int]:
    return tuple(int(np.float64(v).view(np.uint64)) for v in pair)  # type: ignore[return-value]


def test_sincos_near_zero_gives_sincos_bit_for_bit() -> None:
    # Every float within 64 ulps of the threshold on both sides, a dense grid over (-4, 4)
    # (the attitude's range, the yaw's quadrants), signed zeros, and far angles.
    edge = [float(v) for t in (NEAR_ZERO, -NEAR_ZERO)
            for v in np.nextafter(t, np.inf) + np.arange(-64, 65) * np.spacing(t)]  # fmt: skip
    grid = [*np.linspace(-4.0, 4.0, 20_001), 0.0, -0.0, 1e-300, -1e-300, 1e3, -1e4]
    for x in edge + grid:
        assert _bits(sincos_near_zero(float(x))) == _bits(sincos(float(x))), x


@settings(deadline=None, max_examples=500)
@given(st.floats(min_value=-20.0, max_value=20.0, allow_nan=False))
def test_sincos_near_zero_is_sincos(x: float) -> None:
    assert _bits(sincos_near_zero(x)) == _bits(sincos(x))


def test_exp_neg_relative_error_over_its_range() -> None:
    xs = np.linspace(-64.0, 0.0, 20001)
    rel = max(abs(exp_neg(x) / math.exp(x) - 1.0) for x in xs)
    ulps = max(abs(exp_neg(x) - math.exp(x)) / math.ulp(math.exp(x)) for x in xs)
    # Measured 4.4e-16 and 3 ulp (reduction by ln 2, 2^k from the bits); the earlier eight
    # squarings of exp(x / 256) were ~1e-14 (they multiply the polynomial's error by 256).
    assert rel < 1e-15 and ulps <= 4.0
    assert exp_neg(0.0) == 1.0
    assert exp_neg(5.0) == 1.0  # clamped to its range
    assert exp_neg(-1000.0) == exp_neg(-64.0)


@njit
def _fma_jit(a: float, b: float, c: float) -> float:
    return fma(a, b, c)


@njit
def _fma_lanes(a: np.ndarray, b: np.ndarray, c: np.ndarray, out: np.ndarray) -> None:
    for i in range(16):  # a literal trip count: the loop vectoriser widens the fma (v4f64)
        out[i] = fma(a[i], b[i], c[i])


def _rounded_once(a: float, b: float, c: float) -> float:
    """a * b + c computed exactly, then rounded to the nearest double (ties to even)."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


_FMA_CASES = [
    (1.0 + 2.0**-30, 1.0 - 2.0**-30, -1.0),  # exactly -2^-60; a * b + c rounds it to 0
    (0.1, 10.0, -1.0),  # 0.1 * 10 is 1 + 2^-54 exactly: 5.55e-17, not 0
    (1.0 + 2.0**-52, 1.0 + 2.0**-52, -1.0),
    (3.0, 7.0, 0.5),
    (-1.5e300, 1e8, 1.5e308),
    (2.0**-600, 2.0**-600, 0.0),  # underflows to 0 either way
]


@pytest.mark.skipif(not HAS_FMA, reason="no FMA on this CPU: fma is a * b + c")
def test_fma_rounds_once_scalar_and_vectorised() -> None:
    assert _fma_jit(1.0 + 2.0**-30, 1.0 - 2.0**-30, -1.0) == -(2.0**-60)
    assert (1.0 + 2.0**-30) * (1.0 - 2.0**-30) - 1.0 == 0.0  # two roundings lose it
    rng = np.random.default_rng(15)
    a, b = rng.uniform(-2.0, 2.0, 16), rng.uniform(-2.0, 2.0, 16)
    c = -a * b  # the product's rounding error is all that is left
    for k, case in enumerate(_FMA_CASES):
        a[k], b[k], c[k] = case
    out = np.empty(16)
    _fma_lanes(a, b, c, out)
    for i in range(16):
        exact = _rounded_once(a[i], b[i], c[i])
        assert _fma_jit(a[i], b[i], c[i]) == exact
        assert out[i] == exact  # the vectorised loop rounds the same
    assert np.count_nonzero(out[len(_FMA_CASES):]) > 0  # a * b + c would give zeros there


def test_fma_argument_order_on_exact_sums() -> None:
    # With or without FMA hardware: a * b + c where that is exact (not a * c + b, ...).
    for a, b, c in [(3.0, 7.0, 0.5), (-2.0, 0.25, 1.0), (1e10, 1e-10, -1.0)]:
        if a * b + c == _rounded_once(a, b, c):
            assert _fma_jit(a, b, c) == a * b + c


def test_a_cpu_without_fma_gets_the_plain_multiply_add() -> None:
    # NUMBA_CPU_FEATURES="-fma": numba compiles for a CPU without FMA; fma must then be the
    # two-rounding a * b + c (LLVM would otherwise call libm's slow software fma).
    code = (
        "from engine.core import fastmath as F\n"
        "print(F.HAS_FMA, F.fma is F._fma_plain, F.fma(1 + 2**-30, 1 - 2**-30, -1.0))\n"
    )
    env = {**os.environ, "NUMBA_CPU_FEATURES": "-fma"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=True, timeout=300)  # fmt: skip
    assert done.stdout.split() == ["False", "True", "0.0"]
    assert fma is (_fma_llvm if HAS_FMA else _fma_plain)


@njit
def _scale_jit(y: float, t: float) -> float:
    return _scale_by_magic(y, t)


@njit
def _scale_lanes(y: np.ndarray, t: np.ndarray, out: np.ndarray) -> None:
    for i in range(16):  # a literal trip count: vectorised (vpsllq / vpaddq on 4 lanes)
        out[i] = _scale_by_magic(y[i], t[i])


def test_scale_by_magic_is_ldexp_exactly() -> None:
    rng = np.random.default_rng(15)
    ys = rng.uniform(0.5, 2.0, 16 * 13)
    ks = np.arange(-104, 104)  # exp_neg needs k in [-93, 0]; both signs checked
    ts = ks + _ROUND_MAGIC
    assert np.all(ts - _ROUND_MAGIC == ks)  # the magic sum holds k exactly
    for y, k, t in zip(ys, ks, ts, strict=True):
        assert _scale_jit(float(y), float(t)) == math.ldexp(float(y), int(k))
    out = np.empty(16)
    for start in range(0, ks.size, 16):
        y, k, t = ys[start:start + 16], ks[start:start + 16], ts[start:start + 16]
        _scale_lanes(y, t, out)
        assert np.array_equal(out, np.ldexp(y, k))
    # The rounding to k inside exp_neg: the fma rounds x * log2(e) + magic to the nearest integer.
    assert _fma_jit(-2.0, 1.4426950408889634, _ROUND_MAGIC) - _ROUND_MAGIC == -3.0
    assert _fma_jit(-3.4, 1.4426950408889634, _ROUND_MAGIC) - _ROUND_MAGIC == -5.0
    assert _fma_jit(-3.2, 1.4426950408889634, _ROUND_MAGIC) - _ROUND_MAGIC == -5.0
    assert _fma_jit(-0.3, 1.4426950408889634, _ROUND_MAGIC) - _ROUND_MAGIC == 0.0
