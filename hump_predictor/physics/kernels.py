"""Compiled loops of the engine (numba), bit for bit the numpy path's float32 arithmetic.

The numpy path of the engine makes one pass over all samples for every operation of an RK4
step: about thirty passes a step.  These kernels make one pass, each sample's step in
registers, with the same float32 operations in the same order (no fast-math, so no
reassociation and no fused multiply-add): the results are identical to the numpy path's,
which the tests check bit for bit.  They are used for float32 states when numba is installed
(``requirements/dev.txt`` pins it), unless ``HUMP_PREDICTOR_KERNELS=numpy``; the numpy path
stays the reference and the fallback.  numba compiles them on the first call of a process
and caches the machine code beside this file.

Units as in :mod:`~hump_predictor.physics.dynamics`: w = v^2 [m^2/s^2], accelerations
[m/s^2], drag [1/m], wind [m/s], steps [m], times [s].
"""

from __future__ import annotations

import functools
import os
from typing import Any

import numpy as np

from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray, StateArray

ENVIRONMENT = "HUMP_PREDICTOR_KERNELS"  # "numpy": never use the compiled loops


def enabled(dtype: Any) -> bool:
    """Whether the compiled loops integrate a state of ``dtype``: float32, numba installed,
    and not switched off by ``HUMP_PREDICTOR_KERNELS=numpy``."""
    if np.dtype(dtype) != np.float32 or os.environ.get(ENVIRONMENT, "") == "numpy":
        return False
    return _compiled() is not None


@functools.cache
def _compiled() -> dict[str, Any] | None:
    """The kernels, compiled lazily (importing numba costs a few tenths of a second)."""
    try:
        import numba
    except ImportError:
        return None
    jit = numba.njit(cache=True, fastmath=False, error_model="numpy", nogil=True)
    f32 = np.float32
    zero, two, half = f32(0.0), f32(2.0), f32(0.5)

    @jit
    def accel(x: Any, a: Any, d: Any, u: Any) -> Any:
        # acceleration(sqrt(maximum(x, 0)), ...): NaN stays NaN as in numpy.maximum
        r = np.sqrt(zero if x < zero else x) - u
        return a - d * r * abs(r)

    @jit
    def rk4(w: Any, a1: Any, hf: Any, h2: Any, h3: Any, a: Any, d: Any, u: Any) -> Any:
        # dynamics._rk4 with hf = h, h2 = 2.0 * h, h3 = h / 3.0 as the numpy path rounds them
        a2 = accel(w + hf * a1, a, d, u)
        a3 = accel(w + hf * a2, a, d, u)
        a4 = accel(w + h2 * a3, a, d, u)
        return w + h3 * (a1 + two * (a2 + a3) + a4)

    @jit
    def forward_step(
        w: Any, a1: Any, v: Any, h: float, a_s: Any, d: Any, u: Any, moving: Any, all_moving: bool
    ) -> Any:
        n = w.size
        w_rk4 = np.empty(n, np.float32)
        w_new = np.empty(n, np.float32)
        v_new = np.empty(n, np.float32)
        a_end = np.empty(n, np.float32)
        dt = np.empty(n, np.float32)
        hf, h2, h3 = f32(h), f32(2.0 * h), f32(h / 3.0)
        h2t, h23 = f32(2.0 * h), f32((2.0 / 3.0) * h)
        for i in range(n):
            x = rk4(w[i], a1[i], hf, h2, h3, a_s[i], d[i], u[i])
            w_rk4[i] = x
            y = x if (all_moving or moving[i]) else zero
            w_new[i] = y
            vn = np.sqrt(zero if y < zero else y)
            r = vn - u[i]
            an = a_s[i] - d[i] * r * abs(r)
            v_new[i], a_end[i] = vn, an
            # dynamics._step_time
            v0, w0, a0 = v[i], w[i], a1[i]
            total_speed = v0 + vn
            inv = f32(1.0) / total_speed
            tau = (half * total_speed + v0) * inv
            tau = tau * half
            dw = y - w0
            c1 = h2t * a0
            c3 = h2t * (a0 + an) - two * dw
            c2 = dw - c1 - c3
            wm = c3 * tau
            wm = wm + c2
            wm = wm * tau
            wm = wm + c1
            wm = wm * tau
            wm = wm + w0
            wm = f32(1e-30) if wm < f32(1e-30) else wm
            wm = np.sqrt(wm)
            total = f32(1.0) / wm
            total = total + inv
            dt[i] = total * h23
        return w_rk4, w_new, v_new, a_end, dt

    @jit
    def backward(
        w0: Any, nodes: Any, section: Any, a_rows: Any, d: Any, winds: Any, wind_col: Any
    ) -> Any:
        w = w0.copy()
        for j in range(section.size - 1, -1, -1):
            h = nodes[j] - nodes[j + 1]
            hf, h2, h3 = f32(h), f32(2.0 * h), f32(h / 3.0)
            a_row, u_row = a_rows[section[j]], winds[wind_col[j]]
            for i in range(w.size):
                x = w[i]
                r = np.sqrt(x) - u_row[i]
                a1 = a_row[i] - d[i] * r * abs(r)
                y = rk4(x, a1, hf, h2, h3, a_row[i], d[i], u_row[i])
                w[i] = zero if y < zero else y
        return w

    @jit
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
        three = f32(3.0)
        for j in range(section.size - 1, -1, -1):
            left, right = nodes[j], nodes[j + 1]
            pieces = shares.size if starting_any[j] else 1
            a_row = a_rows[section[j]]
            for i in range(w.size):
                if not own_end[i] > left:
                    continue
                hi = f32(left - min(own_end[i], right))
                x = w[i]
                for p in range(pieces):
                    dh = hi * shares[p] if starting_any[j] else hi * f32(1.0)
                    r = np.sqrt(x) - u[i]
                    a1 = a_row[i] - d[i] * r * abs(r)
                    y = rk4(x, a1, dh, two * dh, dh / three, a_row[i], d[i], u[i])
                    x = zero if y < zero else y
                w[i] = x
        return w

    return {
        "forward_step": forward_step,
        "backward": backward,
        "backward_own_ends": backward_own_ends,
    }


def forward_step(
    w: StateArray,
    a1: StateArray,
    v: StateArray,
    h: float,
    a_static: StateArray,
    drag: StateArray,
    wind: StateArray,
    moving: BoolArray,
    all_moving: bool,
) -> tuple[StateArray, StateArray, StateArray, StateArray, StateArray]:
    """One grid step of ``h`` [m] for every sample: the RK4 end w (before any stop is set),
    w with the stopped samples at 0, their speed and acceleration there and the step's time
    (:func:`~hump_predictor.physics.dynamics._step_time`); float32 arrays of shape (n,)."""
    kernels = _compiled()
    assert kernels is not None
    out: tuple[StateArray, StateArray, StateArray, StateArray, StateArray] = kernels[
        "forward_step"
    ](w, a1, v, h, a_static, drag, wind, moving, all_moving)
    return out


def backward(
    w: StateArray,
    nodes: FloatArray,
    section: IndexArray,
    a_rows: StateArray,
    drag: StateArray,
    winds: StateArray,
    wind_col: IndexArray,
) -> StateArray:
    """:func:`~hump_predictor.physics.backward.integrate_backward`'s loop: from the last node
    back to the first, RK4 and the clip at 0 on each interval; shape (m,)."""
    kernels = _compiled()
    assert kernels is not None
    out: StateArray = kernels["backward"](w, nodes, section, a_rows, drag, winds, wind_col)
    return out


def backward_own_ends(
    w: StateArray,
    nodes: FloatArray,
    section: IndexArray,
    a_rows: StateArray,
    drag: StateArray,
    winds: StateArray,
    own_end: FloatArray,
    starting_any: BoolArray,
    shares: StateArray,
) -> StateArray:
    """The loop of each sample ending at its own chainage (``own_end`` [m]); ``starting_any``
    per interval: some end lies in it, so every joined sample crosses it in ``shares``."""
    kernels = _compiled()
    assert kernels is not None
    out: StateArray = kernels["backward_own_ends"](
        w, nodes, section, a_rows, drag, winds, own_end, starting_any, shares
    )
    return out
