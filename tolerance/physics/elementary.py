"""Elementary functions as straight-line arithmetic, so that a compiled loop over vehicles that
calls them vectorises (numba here has no vector math library: a loop calling libm's atan2, exp,
sin or cos does them one lane at a time, and atan2 alone was a third of the 6-DOF's cost).
Each agrees with numpy to within 2 units in the last place over the range it states
(tests/unit/test_elementary.py).
"""

from __future__ import annotations

import math

import numpy as np

from tolerance.physics.block_kernels import inlined, ir_inlined

# Cephes' atan (S. L. Moshier): a rational function on |t| <= 0.66 after range reduction.
_T3P8 = 2.41421356237309504880  # tan(3 pi / 8)
_MOREBITS = 6.123233995736765886130e-17  # pi/2 - float(pi/2)
_P = (-8.750608600031904122785e-1, -1.615753718733365076637e1, -7.500855792314704667340e1,
      -1.228866684490136173410e2, -6.485021904942025371773e1)  # fmt: skip
_Q = (2.485846490142306297962e1, 1.650270098316988542046e2, 4.328810604912902668951e2,
      4.853903996359136964868e2, 1.945506571482613964425e2)  # fmt: skip
# exp(x) = sum x^k / k! to k = 7: its remainder is below 1e-19 for |x| <= EXP_SMALL_MAX.
EXP_SMALL_MAX = 1.0 / 64.0
_INV_FACTORIAL = (1.0 / 5040.0, 1.0 / 720.0, 1.0 / 120.0, 1.0 / 24.0, 1.0 / 6.0, 0.5, 1.0, 1.0)

@ir_inlined
def atan2_upper(y, x):
    """atan2(y, x) for y >= 0 (the upper half plane), rad in [0, pi]; y = x = 0 gives NaN.
    For |x| below 1e-307 (where c |x| in the range tests is subnormal) the error may reach 2e-10."""
    # Cephes' reduction of t = y / |x| to |r| <= tan(pi / 8), with one division.
    ax = abs(x)
    high, mid = y > _T3P8 * ax, y > 0.66 * ax
    r = (-ax if high else (y - ax if mid else y)) / (y if high else (y + ax if mid else ax))
    base = 0.5 * np.pi if high else (0.25 * np.pi if mid else 0.0)
    extra = _MOREBITS if high else (0.5 * _MOREBITS if mid else 0.0)
    z = r * r
    p, q = _P, _Q
    num = (((p[0] * z + p[1]) * z + p[2]) * z + p[3]) * z + p[4]
    den = ((((z + q[0]) * z + q[1]) * z + q[2]) * z + q[3]) * z + q[4]
    ratio = z * num / den
    a = base + (r * ratio + r + extra)
    return a if x >= 0.0 else np.pi - a


@ir_inlined
def exp_small(x):
    """exp(x) for |x| <= EXP_SMALL_MAX, by its Taylor series."""
    c = _INV_FACTORIAL
    return ((((((c[0] * x + c[1]) * x + c[2]) * x + c[3]) * x + c[4]) * x + c[5]) * x + c[6]) * x + c[7]


# exp and sin/cos are compiled into their callers by LLVM (`inlined`), not by numba's own
# inlining: their tables of powers of two then stay out of the callers' alias analysis.

# ln 2 and pi/2 split so that k * (leading part) is exact for the |k| that occur (Cody & Waite;
# the constants of fdlibm's e_exp.c and e_rem_pio2.c).
_LN2_HIGH = 6.93147180369123816490e-01
_LN2_LOW = 1.90821492927058770002e-10
_HALF_PI_1 = 1.57079632673412561417e00
_HALF_PI_2 = 6.07710050630396597660e-11
_HALF_PI_3 = 2.02226624879595063154e-21
# 2^k = _POW2_HIGH[(k + 1024) >> 5] * _POW2_LOW[(k + 1024) & 31], exact for -1022 <= k <= 1023.
_POW2_LOW = np.array([2.0**i for i in range(32)])
_POW2_HIGH = np.array([2.0 ** (32 * i - 1024) for i in range(64)])
_EXP_MIN, _EXP_MAX = -708.0, 709.0  # the normal range of exp


@inlined
def exp(x):
    """e^x for -708 <= x <= 709 (clipped to that range), float64."""
    x = min(max(x, _EXP_MIN), _EXP_MAX)
    k = np.floor(x * (1.0 / math.log(2.0)) + 0.5)
    r = (x - k * _LN2_HIGH) - k * _LN2_LOW  # |r| <= ln(2) / 2
    # Taylor to r^13: the remainder is below 5e-18 on |r| <= 0.35
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r + 1.0
    i = int(k) + 1024
    return p * _POW2_HIGH[i >> 5] * _POW2_LOW[i & 31]


@inlined
def _sin_poly(r):
    """sin r for |r| <= pi/4: Taylor to r^15 (remainder below 5e-17)."""
    r2 = r * r
    p = -1.0 / 1307674368000.0
    p = p * r2 + 1.0 / 6227020800.0
    p = p * r2 - 1.0 / 39916800.0
    p = p * r2 + 1.0 / 362880.0
    p = p * r2 - 1.0 / 5040.0
    p = p * r2 + 1.0 / 120.0
    p = p * r2 - 1.0 / 6.0
    return r + r * r2 * p


@inlined
def _cos_poly(r):
    """cos r for |r| <= pi/4: Taylor to r^16 (remainder below 3e-18)."""
    r2 = r * r
    p = 1.0 / 20922789888000.0
    p = p * r2 - 1.0 / 87178291200.0
    p = p * r2 + 1.0 / 479001600.0
    p = p * r2 - 1.0 / 3628800.0
    p = p * r2 + 1.0 / 40320.0
    p = p * r2 - 1.0 / 720.0
    p = p * r2 + 1.0 / 24.0
    return 1.0 - 0.5 * r2 + r2 * r2 * p


@inlined
def sincos(x):
    """(sin x, cos x) for |x| <= 1e5 rad, float64."""
    k = np.floor(x * (2.0 / math.pi) + 0.5)
    r = ((x - k * _HALF_PI_1) - k * _HALF_PI_2) - k * _HALF_PI_3  # |r| <= pi/4
    s, c = _sin_poly(r), _cos_poly(r)
    quadrant = k - 4.0 * np.floor(0.25 * k)  # x = r + quadrant * pi/2 (mod 2 pi), 0 to 3
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    sin_x, cos_x = (c if odd else s), (s if odd else c)
    return (-sin_x if quadrant >= 2.0 else sin_x), (-cos_x if (quadrant == 1.0) | (quadrant == 2.0) else cos_x)
