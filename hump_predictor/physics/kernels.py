"""Compiled loops of the engine (numba), bit for bit the numpy path's float32 arithmetic.

The numpy path of the engine makes one pass over all samples for every operation of an RK4
step: about thirty passes a step.  These kernels make one pass, each sample's step in
registers, with the same float32 operations in the same order (no fast-math, so no
reassociation and no fused multiply-add): the results are identical to the numpy path's,
which the tests check bit for bit.

They are **opt-in**: ``HUMP_PREDICTOR_KERNELS=numba`` in the environment, with numba
installed (``requirements/dev.txt`` pins it; extra ``fast``), for float32 states.  Measured
here: the engine twice as fast, but importing numba adds about 125 MB to a process's RSS and
0.3-0.6 s to its start (2 s once, when it compiles into its cache beside ``_loops.py``), which
would take a 100,000-sample ensemble with advice over its 300 MB budget.  The numpy path is
the default, the reference and the fallback.

Units as in :mod:`~hump_predictor.physics.dynamics`: w = v^2 [m^2/s^2], accelerations
[m/s^2], drag [1/m], wind [m/s], steps [m], times [s].
"""

from __future__ import annotations

import functools
import os
from types import ModuleType
from typing import Any

import numpy as np

from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray, StateArray

ENVIRONMENT = "HUMP_PREDICTOR_KERNELS"  # "numba": use the compiled loops
COMPILED = "numba"


def enabled(dtype: Any) -> bool:
    """Whether the compiled loops integrate a state of ``dtype``: float32, asked for by
    ``HUMP_PREDICTOR_KERNELS=numba``, and numba installed."""
    if np.dtype(dtype) != np.float32 or os.environ.get(ENVIRONMENT, "") != COMPILED:
        return False
    return _compiled() is not None


@functools.cache
def _compiled() -> ModuleType | None:
    """The kernels' module (:mod:`~hump_predictor.physics._loops`), imported lazily:
    importing numba costs a few tenths of a second, and a float64 run never needs it."""
    try:
        from hump_predictor.physics import _loops
    except ImportError:
        return None
    return _loops


def _loops() -> ModuleType:
    loops = _compiled()
    assert loops is not None  # the callers ask enabled() first
    return loops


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
    out: tuple[StateArray, StateArray, StateArray, StateArray, StateArray] = _loops().forward_step(
        w, a1, v, h, a_static, drag, wind, moving, all_moving
    )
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
    out: StateArray = _loops().backward(w, nodes, section, a_rows, drag, winds, wind_col)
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
    out: StateArray = _loops().backward_own_ends(
        w, nodes, section, a_rows, drag, winds, own_end, starting_any, shares
    )
    return out
