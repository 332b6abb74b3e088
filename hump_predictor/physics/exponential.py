"""exp(x) for x <= 0 in float64, the same on every machine and in the compiled loops.

The wind process's decay over a step, exp(-dt / tau), must be the same number in the numpy
path and in the compiled run (``_kernels.c``'s ``exp_nonpositive``), which the tests check
bit for bit; numpy's own ``exp`` is whichever implementation its build dispatches on the CPU
at hand.  This one is written out: x = k ln2 + r with |r| <= ln2 / 2 (Cody-Waite, the
fdlibm split of ln2), a degree-13 Taylor polynomial of r in Horner form, and the exponent
bits of 2^k, every operation an IEEE float64 one in a fixed order.  Within 2 ulp of the
correctly rounded exp (the tests check it against numpy's); below EXP_FLOOR it returns
exp(EXP_FLOOR) (about 1e-304: a wind whose memory has gone, either way).

Units: dimensionless.
"""

from __future__ import annotations

import math

import numpy as np

from hump_predictor.physics.arrays import FloatArray

EXP_FLOOR = -700.0  # [-] arguments below are taken as this: 2^k stays a normal number
_INV_LN2 = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # k * _LN2_HI is exact for |k| < 2^20
_LN2_LO = 1.90821492927058770002e-10
_EXP_BIAS = 1023.0 + 2.0**52
# 1/13!, 1/12!, ..., 1/1!, 1/0!: Horner's coefficients, highest power first
_TAYLOR = tuple(1.0 / math.factorial(i) for i in range(13, -1, -1))


def exp_nonpositive(x: FloatArray) -> FloatArray:
    """exp(x) [-] for ``x`` <= 0 [-], float64 of any shape (NaN stays NaN).

    Parameters
    ----------
    x : ndarray
        Arguments, <= 0 (the caller's -dt / tau); below EXP_FLOOR taken as EXP_FLOOR.

    Returns
    -------
    ndarray
        exp(x), the shape of ``x``.
    """
    x = np.maximum(np.asarray(x, dtype=np.float64), EXP_FLOOR)
    k = np.rint(x * _INV_LN2)
    r = x - k * _LN2_HI
    r = r - k * _LN2_LO
    p = np.full_like(r, _TAYLOR[0])
    for c in _TAYLOR[1:]:
        p = p * r + c
    # 1023 + 2^52 + k holds k + 1023 in its low mantissa bits: shifted into the exponent
    # field, 2^k (no float-to-integer conversion, which the compiled loops cannot vectorise)
    bits = (k + _EXP_BIAS).view(np.uint64) << np.uint64(52)
    return p * bits.view(np.float64)
