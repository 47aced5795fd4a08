"""numpy's legacy ``RandomState.standard_normal``, bit for bit, as a compiled kernel.

The turbulence's white noise is ``RandomState(seed).standard_normal((n + 1, 2))`` per stream
(``engine.turbulence``), and those numbers are part of every pinned energy. numpy draws them one
at a time through function pointers (~22-25 ns a normal); :func:`standard_normal_fill` makes the
same numbers from the same MT19937 state in blocks (docs/performance.md §5f).

What numpy computes (sources read in numpy 2.x, unchanged since 1.17):

- ``numpy/random/src/mt19937/mt19937.c`` ``mt19937_gen``: the twist, 624 words at a time
  (N = 624, M = 397, MATRIX_A = 0x9908b0df, UPPER_MASK 0x80000000, LOWER_MASK 0x7fffffff),
  run when the position reaches 624 (a fresh ``RandomState(seed)`` is at 624);
- ``numpy/random/src/mt19937/mt19937.h`` ``mt19937_next``: the tempering (``y ^= y >> 11;
  y ^= (y << 7) & 0x9d2c5680; y ^= (y << 15) & 0xefc60000; y ^= y >> 18``) and
  ``mt19937_next_double``: ``a = next >> 5``, ``b = next >> 6``,
  ``(a * 67108864.0 + b) / 9007199254740992.0`` (exact: a 53-bit integer times 2**-53);
- ``numpy/random/src/legacy/legacy-distributions.c`` ``legacy_gauss``: the polar method,
  ``x1 = 2.0 * double - 1.0``, ``x2 = 2.0 * double - 1.0`` (both exact), ``r2 = x1 * x1 +
  x2 * x2``, rejected while ``r2 >= 1.0 || r2 == 0.0``, ``f = sqrt(-2.0 * log(r2) / r2)``; it
  returns ``f * x2`` and keeps ``f * x1`` for the next call (``has_gauss``), so
  ``standard_normal(k)`` is ``f2 x2, f1 x1`` pair after pair, the last ``f * x1`` of an odd
  ``k`` left in the generator (the randomkit ``rk_gauss`` of numpy < 1.17 is the same code).

The bits that could move, and why they do not here:

- ``r2`` and ``-2.0 * log(r2) / r2`` are written in numpy's order; ``engine._jit``'s fast-math
  flags are ``arcp`` and ``nsz`` only, no ``contract``, so ``x1 * x1 + x2 * x2`` is never an
  FMA. ``arcp`` allows ``a / r2`` to become ``a * (1 / r2)``: LLVM does that on x86 for a
  divisor used twice or more (one division by ``r2`` here) or a constant (``/ 2**53``: the
  reciprocal of a power of two is exact); the division stays a ``divsd``/``vdivpd``, each
  quotient correctly rounded like C's (checked bit for bit by ``tests/engine/test_gauss.py``).
- ``math.log`` is LLVM's ``llvm.log.f64``: a call to the process's libm ``log``, the function
  numpy's C code calls. The loop vectoriser widens the loop of logarithms to ``llvm.log.v4f64``,
  which the backend splits into four calls of that same ``log``: this llvmlite has no vector
  maths library (``numba.config.USING_SVML`` is False; with SVML the widened call would be
  another function, and the bit-for-bit test would fail). ``math.sqrt`` is ``sqrtsd`` or
  ``vsqrtpd``, correctly rounded like C's ``sqrt``.

Speed: each block of 624 words is twisted and tempered in loops without branches from index 0
to a constant (vectorised: 8 words to an AVX2 register), its 312 doubles and 156 candidate pairs
``(x1, x2, r2)`` formed; the accepted ones (about pi/4) are packed with a branch-free index, and
only then are their logarithms taken (no mispredicted rejection between two ``log`` calls) and
their square roots, quotients and products computed four at a time. 5.3 ns a normal against
numpy's 22 (docs/performance.md §5f); the ``log`` calls are ~1 ms of the ~2.3 ms of the long
survey's 427 000 normals.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from engine._jit import njit

__all__ = ["MT_N", "mt19937_seed", "standard_normal_fill"]

#: Words of MT19937's state (numpy's ``RK_STATE_LEN``).
MT_N = 624
_MT_M = 397
_MATRIX_A = 0x9908B0DF
_UPPER = 0x80000000
_LOWER = 0x7FFFFFFF
#: Candidate pairs per block: each takes four words (two doubles of two words).
_PAIRS_PER_BLOCK = MT_N // 4


@njit
def mt19937_seed(seed: np.int64 | int, key: NDArray[np.uint32]) -> None:
    """``mt19937_seed`` (``numpy/random/src/mt19937/mt19937.c``, Knuth's multiplier, as
    ``RandomState(seed)`` seeds for an integer ``seed`` in [0, 2**32 - 1]): the 624 words of
    the fresh state, into ``key``; its position is 624 (the twist comes first)."""
    y = np.int64(seed) & 0xFFFFFFFF
    for i in range(MT_N):
        key[i] = y
        y = (1812433253 * (y ^ (y >> 30)) + i + 1) & 0xFFFFFFFF


@njit
def _twist(mt: NDArray[np.uint32]) -> None:
    """``mt19937_gen``: the next 624 words of the state, in place (integers held in int64)."""
    for i in range(MT_N - _MT_M):
        y = (np.int64(mt[i]) & _UPPER) | (np.int64(mt[i + 1]) & _LOWER)
        mt[i] = np.int64(mt[i + _MT_M]) ^ (y >> 1) ^ ((y & 1) * _MATRIX_A)
    for i in range(MT_N - _MT_M, MT_N - 1):
        y = (np.int64(mt[i]) & _UPPER) | (np.int64(mt[i + 1]) & _LOWER)
        mt[i] = np.int64(mt[i + _MT_M - MT_N]) ^ (y >> 1) ^ ((y & 1) * _MATRIX_A)
    y = (np.int64(mt[MT_N - 1]) & _UPPER) | (np.int64(mt[0]) & _LOWER)
    mt[MT_N - 1] = np.int64(mt[_MT_M - 1]) ^ (y >> 1) ^ ((y & 1) * _MATRIX_A)


@njit
def _temper(word: np.uint32) -> np.int64:
    """``mt19937_next``'s tempering of one state word (a 32-bit output, held in int64)."""
    y = np.int64(word)
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


@njit
def standard_normal_fill(
    key: NDArray[np.uint32], pos: np.int64 | int, out: NDArray[np.float64]
) -> None:
    """Fill ``out`` (1-D) with ``RandomState.standard_normal(out.size)`` of the generator whose
    legacy MT19937 state is ``key`` (624 words) at position ``pos`` (a multiple of 4 in
    [0, 624]; 624 for a fresh ``RandomState(seed)``), with no Gaussian kept (``has_gauss`` 0).

    ``key`` is not modified (the state is copied). Pass ``pos`` as ``np.int64``: a Python int
    compiles another signature.
    """
    n = out.size
    pairs = (n + 1) // 2  # the last one gives one number when n is odd
    mt = key.copy()
    ta = np.empty(MT_N // 2, np.int32)  # a = word >> 5 of each double
    tb = np.empty(MT_N // 2, np.int32)  # b = word >> 6
    u = np.empty(MT_N // 2)  # 2 * double - 1
    ax1 = np.empty(_PAIRS_PER_BLOCK)  # the accepted pairs (packed)
    ax2 = np.empty(_PAIRS_PER_BLOCK)
    ar2 = np.empty(_PAIRS_PER_BLOCK)
    f = np.empty(_PAIRS_PER_BLOCK)  # log(r2), then sqrt(-2 log(r2) / r2)
    p = pos
    done = 0
    while done < pairs:
        if p >= MT_N:
            _twist(mt)
            p = 0
        # The whole block, even before ``p`` (a state part read): loops from 0 to a constant
        # are vectorised, from a variable start they are not (1.6 ms against 0.25 ms for the
        # 1 743 blocks of 427 000 normals).
        for i in range(MT_N // 2):  # temper the words, evens and odds apart
            ta[i] = np.int32(_temper(mt[2 * i]) >> 5)
            tb[i] = np.int32(_temper(mt[2 * i + 1]) >> 6)
        for i in range(MT_N // 2):
            u[i] = 2.0 * ((ta[i] * 67108864.0 + tb[i]) / 9007199254740992.0) - 1.0
        k = 0
        for j in range(p // 4, _PAIRS_PER_BLOCK):  # pack the accepted pairs, branch-free
            x1 = u[2 * j]
            x2 = u[2 * j + 1]
            r2 = x1 * x1 + x2 * x2
            ax1[k] = x1
            ax2[k] = x2
            ar2[k] = r2
            k += (r2 < 1.0) & (r2 != 0.0)
        k = min(k, pairs - done)
        for i in range(k):  # libm's log (four scalar calls a widened step), nothing between
            f[i] = math.log(ar2[i])
        for i in range(k):
            f[i] = math.sqrt(-2.0 * f[i] / ar2[i])
        both = min(k, n // 2 - done)  # pairs whose two numbers are wanted
        for i in range(both):
            out[2 * (done + i)] = f[i] * ax2[i]
            out[2 * (done + i) + 1] = f[i] * ax1[i]
        if both < k:  # odd n: the last pair's first number only (numpy keeps f * x1)
            out[2 * (done + both)] = f[both] * ax2[both]
        done += k
        p = MT_N
