"""The compiled loops of :mod:`hump_predictor.physics.kernels` (numba, imported only there).

Module-level functions so that numba's cache (beside this file) serves every later process:
compiling all of them takes about 2 s, loading them from the cache a few tenths.
"""

# mypy: disable-error-code="misc"
from __future__ import annotations

from typing import Any

import numba
import numpy as np

from hump_predictor.physics.grading import (
    REFINE_BACKWARD_RATIO,
    REFINE_FROM_REST_LEVEL,
    REFINE_MAX_PIECES,
    REFINE_PER_SCALE,
)

# no fast-math: no reassociation or fused multiply-add, so the numpy path's float32 results
JIT = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
F32 = np.float32
ZERO, HALF, ONE, TWO, THREE = F32(0.0), F32(0.5), F32(1.0), F32(2.0), F32(3.0)
REFINE, MAX_PIECES = F32(REFINE_PER_SCALE), F32(REFINE_MAX_PIECES)
BACKWARD = F32(REFINE_BACKWARD_RATIO)


@JIT
def accel(x: Any, a: Any, d: Any, u: Any) -> Any:
    # acceleration(sqrt(maximum(x, 0)), ...): NaN stays NaN as in numpy.maximum
    r = np.sqrt(ZERO if x < ZERO else x) - u
    return a - d * r * abs(r)


@JIT
def rk4(w: Any, a1: Any, hf: Any, h2: Any, h3: Any, a: Any, d: Any, u: Any) -> Any:
    # dynamics._rk4 with hf = h, h2 = 2.0 * h, h3 = h / 3.0 as the numpy path rounds them
    a2 = accel(w + hf * a1, a, d, u)
    a3 = accel(w + hf * a2, a, d, u)
    a4 = accel(w + h2 * a3, a, d, u)
    return w + h3 * (a1 + TWO * (a2 + a3) + a4)


@JIT
def forward_step(
    w: Any, a1: Any, v: Any, h: float, a_s: Any, d: Any, u: Any, moving: Any, all_moving: bool
) -> Any:
    n = w.size
    w_rk4 = np.empty(n, np.float32)
    w_new = np.empty(n, np.float32)
    v_new = np.empty(n, np.float32)
    a_end = np.empty(n, np.float32)
    dt = np.empty(n, np.float32)
    hf, h2, h3, h23 = F32(h), F32(2.0 * h), F32(h / 3.0), F32((2.0 / 3.0) * h)
    for i in range(n):
        x = rk4(w[i], a1[i], hf, h2, h3, a_s[i], d[i], u[i])
        w_rk4[i] = x
        y = x if (all_moving or moving[i]) else ZERO
        w_new[i] = y
        vn = np.sqrt(ZERO if y < ZERO else y)
        r = vn - u[i]
        an = a_s[i] - d[i] * r * abs(r)
        v_new[i], a_end[i] = vn, an
        # dynamics._step_time
        v0, w0, a0 = v[i], w[i], a1[i]
        total_speed = v0 + vn
        inv = ONE / total_speed
        tau = (HALF * total_speed + v0) * inv
        tau = tau * HALF
        dw = y - w0
        c1 = h2 * a0
        c3 = h2 * (a0 + an) - TWO * dw
        c2 = dw - c1 - c3
        wm = c3 * tau
        wm = wm + c2
        wm = wm * tau
        wm = wm + c1
        wm = wm * tau
        wm = wm + w0
        wm = F32(1e-30) if wm < F32(1e-30) else wm
        wm = np.sqrt(wm)
        total = ONE / wm
        total = total + inv
        dt[i] = total * h23
    return w_rk4, w_new, v_new, a_end, dt


@JIT
def refined(x: Any, y: Any, a1: Any, h: Any, a: Any, d: Any, u: Any) -> Any:
    # backward._refined of one sample: y, the step of h back from x, redone in pieces
    if not y > BACKWARD * x:
        return y
    level = REFINE_FROM_REST_LEVEL  # dynamics._levels(y, x), the finest from rest
    if x > ZERO:
        need = np.ceil(REFINE * (y - x) / x)
        pieces = TWO if need < TWO else (MAX_PIECES if need > MAX_PIECES else need)
        level = 1
        while F32(2**level) < pieces:
            level += 1
    z = x
    for i in range(level + 1):
        hs = F32(h * 0.5 ** (level - max(i - 1, 0)))
        a_now = a1 if i == 0 else accel(z, a, d, u)
        w2 = rk4(z, a_now, hs, TWO * hs, hs / THREE, a, d, u)
        z = ZERO if w2 < ZERO else w2
    return z


@JIT
def backward(
    w0: Any, nodes: Any, section: Any, a_rows: Any, d: Any, winds: Any, wind_col: Any
) -> Any:
    w = w0.copy()
    for j in range(section.size - 1, -1, -1):
        h = nodes[j] - nodes[j + 1]
        hf, h2, h3 = F32(h), F32(2.0 * h), F32(h / 3.0)
        a_row, u_row = a_rows[section[j]], winds[wind_col[j]]
        for i in range(w.size):
            x = w[i]
            r = np.sqrt(x) - u_row[i]
            a1 = a_row[i] - d[i] * r * abs(r)
            y = rk4(x, a1, hf, h2, h3, a_row[i], d[i], u_row[i])
            y = ZERO if y < ZERO else y
            w[i] = refined(x, y, a1, h, a_row[i], d[i], u_row[i])
    return w


@JIT
def backward_own_ends(
    w0: Any,
    nodes: Any,
    section: Any,
    a_rows: Any,
    d: Any,
    u: Any,
    own_end: Any,
    starting_any: Any,
    shares: Any,
) -> Any:
    w = w0.copy()
    for j in range(section.size - 1, -1, -1):
        left, right = nodes[j], nodes[j + 1]
        pieces = shares.size if starting_any[j] else 1
        a_row = a_rows[section[j]]
        for i in range(w.size):
            if not own_end[i] > left:
                continue
            hi = F32(left - min(own_end[i], right))
            x = w[i]
            for p in range(pieces):
                dh = hi * shares[p] if starting_any[j] else hi  # the numpy path's h * 1.0
                r = np.sqrt(x) - u[i]
                a1 = a_row[i] - d[i] * r * abs(r)
                y = rk4(x, a1, dh, TWO * dh, dh / THREE, a_row[i], d[i], u[i])
                y = ZERO if y < ZERO else y
                x = refined(x, y, a1, dh, a_row[i], d[i], u[i])
            w[i] = x
    return w
