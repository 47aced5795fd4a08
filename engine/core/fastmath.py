"""Branch-free sin, cos and exp from polynomials, so that loops over runs vectorise.

LLVM only vectorises a loop that calls no library functions, and the pip build of llvmlite has
no vector maths library; these replace ``math.sin``/``math.cos``/``math.exp`` inside the
derivative function, where they sit in the loop over the runs flown side by side.

sin and cos: Cody-Waite reduction by pi/2 (two-part constant), then the fdlibm kernels
``__kernel_sin``/``__kernel_cos`` on [-pi/4, pi/4] (error below 1 ulp there), and the quadrant
chosen with selects. Accurate to a few ulp for |x| < 1e5 (the angles here are radians of
attitude and heading). exp: for arguments in [-64, 0] only (the battery's exponential zone),
reduction by ln 2, Taylor series of the remainder to degree 12, and the power of two written
into the exponent bits (relative error about 2e-16).

fma(a, b, c): ``a * b + c`` rounded once, as ``llvm.fma.f64``, where the CPU numba compiles for
has FMA (:data:`HAS_FMA`). Unlike LLVM's ``contract`` flag, which fuses multiply-adds where its
passes see fit and so differently in vectorised and scalar code, an explicit fma is the same
operation in both: the loop vectoriser widens it to ``llvm.fma.v4f64`` (``vfmadd...pd``), the
scalar path keeps ``vfmadd...sd``, and both round exactly once, so a lane of a block still
equals the same run flown alone bit for bit. On a CPU without FMA it is the plain ``a * b + c``
(two roundings; LLVM would otherwise call libm's software fma): results then differ from an FMA
machine's in the last bits, but each machine is still bit-for-bit repeatable. (numba keys its
cache on the target CPU's name and features too, so machine code compiled with FMA is never
loaded where there is none.)
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numba
import numpy as np
from llvmlite import ir
from numba.core import codegen, types
from numba.extending import intrinsic

from engine._jit import njit


def _target_has_fma() -> bool:
    """Whether numba compiles for a CPU with FMA (its own rule: ``NUMBA_CPU_FEATURES`` if set,
    else the host's features as LLVM reports them)."""
    features = numba.config.CPU_FEATURES  # type: ignore[attr-defined]
    if features is None:
        features = codegen.get_host_cpu_features()  # type: ignore[no-untyped-call]
    return "+fma" in str(features).split(",")


#: True where :func:`fma` is the single-rounding hardware instruction (checked once at import).
HAS_FMA = _target_has_fma()


@intrinsic
def _fma_llvm(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """``llvm.fma.f64``: a * b + c with one rounding."""
    if not all(isinstance(x, (types.Float, types.Integer)) for x in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def lower(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        x, y, z = (context.cast(builder, v, t, types.float64)
                   for v, t in zip(args, signature.args, strict=True))  # fmt: skip
        return builder.fma(x, y, z)  # the llvm.fma.f64 intrinsic

    return sig, lower


@njit
def _fma_plain(a: float, b: float, c: float) -> float:
    """a * b + c, two roundings (a CPU without FMA)."""
    return a * b + c


#: ``fma(a, b, c)`` = a * b + c; rounded once where :data:`HAS_FMA` (module docstring).
fma = cast(Callable[[float, float, float], float], _fma_llvm if HAS_FMA else _fma_plain)

_TWO_OVER_PI = 0.636619772367581382433
_PIO2_HI = 1.57079632673412561417e00  # first 33 bits of pi/2
_PIO2_LO = 6.07710050650619224932e-11  # pi/2 - _PIO2_HI

_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11


@njit
def _sincos_reduced(r: float) -> tuple[float, float]:
    """(sin r, cos r) for |r| <= pi/4: the polynomials of :func:`sincos`."""
    z = r * r
    ps = fma(z, fma(z, fma(z, fma(z, fma(z, _S6, _S5), _S4), _S3), _S2), _S1)
    pc = fma(z, fma(z, fma(z, fma(z, fma(z, _C6, _C5), _C4), _C3), _C2), _C1)
    return fma(r * z, ps, r), fma(z * z, pc, fma(-0.5, z, 1.0))


@njit
def sincos(x: float) -> tuple[float, float]:
    """(sin x, cos x) without library calls or branches (the lanes' loops vectorise it)."""
    k = np.floor(fma(x, _TWO_OVER_PI, 0.5))  # a float: math.floor would make an int64
    r = fma(-k, _PIO2_LO, fma(-k, _PIO2_HI, x))
    s, c = _sincos_reduced(r)
    q = k - 4.0 * np.floor(k * 0.25)  # quadrant 0..3
    sin_x = s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))
    cos_x = c if q == 0.0 else (-s if q == 1.0 else (-c if q == 2.0 else s))
    return sin_x, cos_x


#: Below this |x|, :func:`sincos_near_zero` skips the reduction: x (2 / pi) + 0.5 then lies in
#: (0.003, 0.997), so :func:`sincos`'s k is 0, its r is x exactly (-0 * c + x) and its
#: quadrant 0: the same two numbers. (pi / 4 = 0.7854; the margin keeps the rounded sum < 1.)
NEAR_ZERO = 0.78


@njit
def sincos_near_zero(x: float) -> tuple[float, float]:
    """:func:`sincos`, the same numbers, with a branch that skips the argument reduction near
    zero (roll and pitch in flight, the yaw on legs near north): for a single lane's scalar
    code, where the branch is predicted. In a loop over lanes a branch would stop the
    vectoriser, or be made a select that computes both sides: use :func:`sincos` there."""
    if abs(x) < NEAR_ZERO:
        return _sincos_reduced(x)
    return sincos(x)


_INV_FACTORIAL = (1.0, 1.0, 1.0 / 2.0, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 720.0,
                  1.0 / 5040.0, 1.0 / 40320.0, 1.0 / 362880.0, 1.0 / 3628800.0,
                  1.0 / 39916800.0, 1.0 / 479001600.0)  # fmt: skip

#: 1.5 * 2^52: adding it to a number of magnitude below 2^51 rounds it to an integer k (ties to
#: even) and leaves k in the low bits of the sum's mantissa (two's complement, as the sum's
#: bits are those of 1.5 * 2^52 plus k).
_ROUND_MAGIC = 6755399441055744.0
_LOG2_E = 1.4426950408889634074
_LN2_HI = 6.93147180369123816490e-01  # ln 2, upper 32 bits (fdlibm's ln2_hi: k * it is exact)
_LN2_LO = 1.90821492927058770002e-10  # ln 2 - _LN2_HI


@intrinsic
def _scale_by_magic_llvm(typingctx: Any, y: Any, t: Any) -> Any:
    """``y * 2^k`` where ``t`` = :data:`_ROUND_MAGIC` + k, by integer arithmetic on the bits.

    The low 12 bits of ``t``'s bit pattern are k modulo 2^12; shifted left by 52 they are k in
    the exponent field, and an integer add of that to ``y``'s bits multiplies y by 2^k exactly
    (no rounding) as long as the result stays a normal number. LLVM ``bitcast``, ``shl`` and
    ``add`` on i64: vectorised to ``vpsllq``/``vpaddq`` (AVX2), no conversion instruction.
    """
    if not all(isinstance(x, types.Float) for x in (y, t)):
        return None
    sig = types.float64(types.float64, types.float64)

    def lower(context: Any, builder: ir.IRBuilder, signature: Any, args: Any) -> Any:
        i64 = ir.IntType(64)
        yv, tv = (context.cast(builder, v, ty, types.float64)
                  for v, ty in zip(args, signature.args, strict=True))  # fmt: skip
        exponent = builder.shl(builder.bitcast(tv, i64), ir.Constant(i64, 52))
        bits = builder.add(builder.bitcast(yv, i64), exponent)
        return builder.bitcast(bits, ir.DoubleType())

    return sig, lower


#: :func:`_scale_by_magic_llvm` as numba code calls it: ``_scale_by_magic(y, t)``.
_scale_by_magic = cast(Callable[[float, float], float], _scale_by_magic_llvm)


@njit
def exp_neg(x: float) -> float:
    """exp(x) for x in [-64, 0] (clamped to it): the battery model's exponential term.

    x = k ln 2 + r with k = round(x / ln 2) and |r| <= ln2 / 2 (Cody-Waite, ln 2 in two parts);
    e^r by its Taylor series to degree 12 (remainder below 2e-16 relative), then times 2^k
    written into the exponent bits (:func:`_scale_by_magic_llvm`): no squarings, whose rounding
    errors the old version (x / 256, then eight squarings) multiplied by 256.
    """
    xc = min(max(x, -64.0), 0.0)
    t = fma(xc, _LOG2_E, _ROUND_MAGIC)  # _ROUND_MAGIC + k, rounded once
    k = t - _ROUND_MAGIC  # exact
    z = fma(-k, _LN2_LO, fma(-k, _LN2_HI, xc))
    # Estrin's scheme: a shorter dependency chain than Horner's on this critical path.
    f = _INV_FACTORIAL
    z2 = z * z
    z4 = z2 * z2
    z8 = z4 * z4
    p01, p23, p45 = fma(f[1], z, f[0]), fma(f[3], z, f[2]), fma(f[5], z, f[4])
    p67, p89, p1011 = fma(f[7], z, f[6]), fma(f[9], z, f[8]), fma(f[11], z, f[10])
    y = fma(fma(p67, z2, p45), z4, fma(p23, z2, p01))
    y = fma(fma(f[12], z4, fma(p1011, z2, p89)), z8, y)
    return _scale_by_magic(y, t)
