"""Compiled loops of the engine (C), bit for bit the numpy path's arithmetic.

The numpy path of the engine makes one pass over all samples for every operation of an RK4
step: about thirty passes a step.  These loops (``_kernels.c``, built with the package and
loaded with :mod:`ctypes`) make one pass, each sample's step in registers, with the same
float32 (and, for the coupling-point roll, float64) operations in the same order (no fused
multiply-add, no reassociation): the results are identical to the numpy path's, which the
tests check bit for bit.  The sample loops vectorise (AVX-512 or AVX2 where the CPU has it,
picked when the library loads); the longer calls run in two shares of samples on two
threads (:mod:`~hump_predictor.physics.threads`).  The forward run crosses a whole stretch
between retarders in one call (:func:`forward_run`, a wind process advanced in it); the
selections behind :mod:`~hump_predictor.physics.order` are here too.

They run by default for float32 states.  ``HUMP_PREDICTOR_KERNELS=numpy`` in the
environment asks for the numpy path, which is also what runs for float64 states (the
references) and where the library was not built (a build without a C compiler): the numpy
path is the reference and the fallback.  The library adds no measurable memory or start-up
time (tens of kilobytes, loaded once).

Units as in :mod:`~hump_predictor.physics.dynamics`: w = v^2 [m^2/s^2], accelerations
[m/s^2], drag [1/m], wind [m/s], steps [m], times [s].
"""

from __future__ import annotations

import ctypes
import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hump_predictor.physics import threads
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray, StateArray
from hump_predictor.physics.grading import (
    REFINE_BACKWARD_RATIO,
    REFINE_FROM_REST_LEVEL,
    REFINE_MAX_PIECES,
    REFINE_PER_SCALE,
)

ENVIRONMENT = "HUMP_PREDICTOR_KERNELS"  # "numpy": the numpy path even where the loops exist
NUMPY = "numpy"
LIBRARY = "_kernels"  # the shared library's name in this folder: _kernels<suffix>.so
F32 = np.float32  # the state's dtype in the loops

# argument types: an array's address (``_call`` makes it C-contiguous in the loop's dtype
# and keeps it alive), an int64 count, a float64 scalar
_P: Any = ctypes.c_void_p
_N: Any = ctypes.c_int64
_D: Any = ctypes.c_double


class _Grading(ctypes.Structure):
    """:mod:`~hump_predictor.physics.grading`'s constants, as the loops read them."""

    _fields_ = (
        ("per_scale", ctypes.c_float),
        ("max_pieces", ctypes.c_float),
        ("backward_ratio", ctypes.c_float),
        ("from_rest_level", ctypes.c_int64),
    )


_GRADING = _Grading(
    REFINE_PER_SCALE, REFINE_MAX_PIECES, REFINE_BACKWARD_RATIO, REFINE_FROM_REST_LEVEL
)


def available() -> bool:
    """Whether the compiled loops run: the library built, and the numpy path not asked for
    (``HUMP_PREDICTOR_KERNELS=numpy``)."""
    return os.environ.get(ENVIRONMENT, "") != NUMPY and _library() is not None


def enabled(dtype: Any) -> bool:
    """Whether the compiled loops integrate a state of ``dtype``: float32 (the engine's
    float64 references stay numpy) and :func:`available`."""
    return np.dtype(dtype) == np.float32 and available()


@functools.cache
def _library() -> ctypes.CDLL | None:
    """The loops' shared library, loaded once; None where it was not built."""
    found = sorted(Path(__file__).parent.glob(f"{LIBRARY}*.so"))
    if not found:
        return None
    lib = ctypes.CDLL(str(found[0]))
    lib.hp_forward_step.restype = _N
    lib.hp_forward_step.argtypes = [_N, _P, _P, _P, _D, _D] + [_P] * 13 + [_Grading]
    lib.hp_forward_run.restype = _N
    lib.hp_forward_run.argtypes = (
        [_N, _N, _N, _P, _P, _P, _N, _P] + [_P] * 7 + [_N, _P, _N, _N] + [_P] * 5 + [_N, _D, _D]
    ) + [_Grading]
    lib.hp_exp_nonpositive.restype = None
    lib.hp_exp_nonpositive.argtypes = [_N, _P, _P]
    lib.hp_select_rows_f32.restype = _N
    lib.hp_select_rows_f32.argtypes = [_N, _N, _P, _N, _P, _N, _P]
    lib.hp_select_f64.restype = _N
    lib.hp_select_f64.argtypes = [_N, _P, _P, _N, _P]
    lib.hp_shift_roll.restype = _N
    lib.hp_shift_roll.argtypes = [_N, _N, _D] + [_P] * 10
    lib.hp_backward.restype = _N
    lib.hp_backward.argtypes = [_N, _P, _N, _P, _P, _P, _N, _P, _P, _P, _Grading]
    lib.hp_backward_own_ends.restype = _N
    lib.hp_backward_own_ends.argtypes = (
        [_N, _P, _N, _P, _P, _P, _N, _N] + [_P] * 4 + [_N, _P, _Grading]
    )
    return lib


def _call(function: str, *args: Any) -> Any:
    """The library's ``function`` called on ``args``: an ``(array, dtype)`` pair passes the
    address of the array made C-contiguous in that dtype, an array (an output, allocated so)
    its own address, anything else itself.  The arrays stay alive until the call returns."""
    lib = _library()
    assert lib is not None  # the callers ask enabled() first
    kept: list[Any] = []  # alive until the call returns
    passed = []
    for arg in args:
        if isinstance(arg, tuple):
            arg = np.ascontiguousarray(arg[0], dtype=arg[1])
        if isinstance(arg, np.ndarray):
            assert arg.flags.c_contiguous
            kept.append(arg)
            arg = arg.ctypes.data
        passed.append(arg)
    return getattr(lib, function)(*passed)


def forward_step(
    w: StateArray,
    a1: StateArray,
    v: StateArray,
    h: float,
    start_m: float,
    a_static: StateArray,
    drag: StateArray,
    wind: StateArray,
    moving: BoolArray,
    t: FloatArray,
    stop: FloatArray,
) -> tuple[StateArray, StateArray, StateArray, StateArray, FloatArray, int]:
    """:func:`~hump_predictor.physics.dynamics._step`: one grid step of ``h`` [m] from
    ``start_m`` [m] for every sample, the crawling ones in graded pieces.  Returns w, v and
    a at its end, its time [s], the time since release after it (where still moving) [s] and
    how many samples stopped in it; ``moving`` and ``stop`` [m] (float64) are updated in place.
    Float32 states of shape (n,)."""
    n = w.size
    if moving.dtype != np.bool_ or stop.dtype != np.float64:
        raise TypeError("forward_step: moving must be bool and stop float64, updated in place")
    w_new, v_new, a_end, dt, x_rk4 = (np.empty(n, F32) for _ in range(5))
    t_new = np.empty(n, np.float64)
    stopped: int = _call(
        "hp_forward_step",
        n,
        (w, F32),
        (a1, F32),
        (v, F32),
        float(h),
        float(start_m),
        (a_static, F32),
        (drag, F32),
        (wind, F32),
        moving,
        (t, np.float64),
        t_new,
        stop,
        w_new,
        v_new,
        a_end,
        dt,
        x_rk4,
        np.empty(n, np.int64),  # the crawling samples' indices
        _GRADING,
    )
    return w_new, v_new, a_end, dt, t_new, stopped


@dataclass
class RunState:
    """The samples' state that :func:`forward_run` advances in place, shape (n,) each:
    w [m^2/s^2], v [m/s], a1 [m/s^2] (float32), the wind u [m/s] (float32), the time since
    release t [s], moving, and where each stopped, stop [m] (float64, NaN while moving)."""

    w: StateArray
    v: StateArray
    a1: StateArray
    wind: StateArray
    t: FloatArray
    moving: BoolArray
    stop: FloatArray


@dataclass(frozen=True)
class RunOutputs:
    """Where :func:`forward_run` writes the report columns it passes: ``speed``, ``time`` and
    ``wind`` (or None), shape (n, columns) float64, C-contiguous; ``first`` the first
    column it may write and ``col_node`` (the grid node index of each column from
    ``first``) where each lies."""

    speed: FloatArray
    time: FloatArray
    wind: FloatArray | None
    first: int
    col_node: IndexArray


@dataclass(frozen=True)
class OUSteps:
    """A wind process advanced in the run (:class:`~hump_predictor.physics.dynamics.OUPath`):
    each sample's mean ``base`` [m/s] (n,), ``sigma`` [m/s], time scale ``tau`` [s] and
    ``z``, one row of n standard normals per step (steps, n)."""

    base: FloatArray
    sigma: float
    tau: float
    z: FloatArray


def forward_run(
    state: RunState,
    first: int,
    last: int,
    nodes: FloatArray,
    section: IndexArray,
    a_rows: StateArray,
    current: int,
    drag: StateArray,
    outputs: RunOutputs,
    ou: OUSteps | None,
) -> int:
    """:func:`~hump_predictor.physics.dynamics.integrate_distance`'s steps ``first`` ..
    ``last`` - 1 in one call per share of samples: each step as :func:`forward_step`, then
    (with ``ou``) the wind advanced as the process's ``advance`` and a1 with it; a step into
    a new section recomputes a1 from its row of ``a_rows`` (sections, n) [m/s^2]
    (``current``: the section ``state.a1`` is of).  After every step but the last, the
    columns of ``outputs`` whose node it reached are written; the last node's columns are
    the caller's (its caps).  ``state`` is advanced in place; returns how many samples
    stopped.  Two shares of samples on two threads (:mod:`threads`)."""
    n = state.w.size
    rows = np.ascontiguousarray(a_rows, F32)
    d = np.ascontiguousarray(drag, F32)
    fixed = ((nodes, np.float64), (section, np.int64))
    cols = (outputs.col_node, np.int64)
    stride = int(outputs.speed.shape[1])
    status: list[int] = []

    def at(array: Any, lo: int, column: int = 0) -> int:
        return int(array.ctypes.data) + (lo * stride + column) * int(array.itemsize)

    def share(lo: int, hi: int) -> None:
        status.append(
            _call(
                "hp_forward_run",
                hi - lo,
                first,
                last,
                *fixed,
                rows.ctypes.data + lo * rows.itemsize,
                n,
                d[lo:hi],
                *(x[lo:hi] for x in (state.wind, state.w, state.v, state.a1, state.moving)),
                state.t[lo:hi],
                state.stop[lo:hi],
                current,
                cols,
                outputs.col_node.size,
                stride,
                at(outputs.speed, lo, outputs.first),
                at(outputs.time, lo, outputs.first),
                None if outputs.wind is None else at(outputs.wind, lo, outputs.first),
                None if ou is None else ou.base[lo:hi],
                None if ou is None else ou.z.ctypes.data + lo * ou.z.itemsize,
                n,
                0.0 if ou is None else ou.sigma,
                1.0 if ou is None else ou.tau,
                _GRADING,
            )
        )

    threads.split(share, n, n * max(last - first, 1))
    _check(status, "forward run")
    return sum(status)


def exp_nonpositive(x: FloatArray) -> FloatArray:
    """The compiled :func:`~hump_predictor.physics.exponential.exp_nonpositive` [-] of
    ``x`` [-] (float64, shape (m,)): the run's wind decay, for the tests."""
    values = np.ascontiguousarray(x, np.float64)
    out = np.empty_like(values)
    _call("hp_exp_nonpositive", values.size, values, out)
    return out


def select_rows(rows: NDArray[np.float32], ranks: IndexArray) -> NDArray[np.float32]:
    """The entries of each float32 row (k, n) that an ascending sort (NaN last) puts at its
    ``ranks`` (k, m), ascending and < n; shape (k, m).  Rows in two shares on two threads."""
    values = np.ascontiguousarray(rows, F32)
    at = np.ascontiguousarray(ranks, np.int64)
    k, n = values.shape
    m = at.shape[1]
    out = np.empty((k, m), F32)
    status: list[int] = []

    def share(lo: int, hi: int) -> None:
        status.append(
            _call(
                "hp_select_rows_f32",
                hi - lo,
                n,
                values[lo:hi],
                n,
                at[lo:hi],
                m,
                out[lo:hi],
            )
        )

    threads.split(share, k, k * n)
    _check(status, "selection")
    return out


def select(values: FloatArray, ranks: IndexArray) -> FloatArray:
    """The float64 entries (n,) that an ascending sort (NaN last) puts at ``ranks`` (m,),
    ascending and < n; shape (m,)."""
    x = np.ascontiguousarray(values, np.float64)
    at = np.ascontiguousarray(ranks, np.int64)
    out = np.empty(at.size, np.float64)
    _check([_call("hp_select_f64", x.size, x, at, at.size, out)], "selection")
    return out


def shift_roll(
    w: FloatArray,
    h: FloatArray,
    stop: FloatArray,
    a_static: FloatArray,
    drag: FloatArray,
    wind: FloatArray,
    steps: int,
    min_speed_mps: float,
) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray]:
    """:func:`~hump_predictor.physics.shift.shift_last_point`'s roll: each sample from ``w``
    [m^2/s^2] at ``stop`` [m] over ``steps`` RK4 steps of ``h`` [m] in float64; returns its
    speed at the end [m/s], the running time [s], whether it stalled forwards and where [m]."""
    n = w.size
    root, dt, at = (np.empty(n, np.float64) for _ in range(3))
    stalled = np.empty(n, np.bool_)
    inputs = [np.ascontiguousarray(x, np.float64) for x in (w, h, stop, a_static, drag, wind)]

    status: list[int] = []

    def share(lo: int, hi: int) -> None:
        outputs = (root, dt, stalled, at)
        status.append(
            _call(
                "hp_shift_roll",
                hi - lo,
                steps,
                float(min_speed_mps),
                *(x[lo:hi] for x in inputs),
                *(x[lo:hi] for x in outputs),
            )
        )

    threads.split(share, n, 4 * n * steps)  # four slopes a step
    _check(status, "coupling-point roll")
    return root, dt, stalled, at


def backward(
    w: StateArray,
    nodes: FloatArray,
    section: IndexArray,
    a_rows: StateArray,
    drag: StateArray,
    winds: StateArray,
    wind_col: IndexArray,
    blocks: int = 1,
) -> StateArray:
    """:func:`~hump_predictor.physics.backward.integrate_backward`'s loop: from the last node
    back to the first, RK4 and the clip at 0 on each interval, the crawling samples refined.
    ``w`` (m,): ``blocks`` targets of the same n samples stacked, m = blocks n; ``a_rows``
    (sections, n), ``drag`` (n,) and ``winds`` (wind columns, n) are the samples' own, read
    for every block.  The samples in two shares on two threads (:mod:`threads`), half of each
    block to each."""
    out = np.array(w, dtype=F32)  # integrated in place
    rows, wind_rows = np.ascontiguousarray(a_rows, F32), np.ascontiguousarray(winds, F32)
    d, n = np.ascontiguousarray(drag, F32), rows.shape[1]
    fixed = ((nodes, np.float64), (section, np.int64))
    status: list[int] = []

    def piece(lo: int, hi: int, at: int) -> None:  # stacked lo..hi, sample at..at + hi - lo
        status.append(
            _call(
                "hp_backward",
                hi - lo,
                out[lo:hi],
                section.size,
                *fixed,
                rows.ctypes.data + at * rows.itemsize,  # these samples of every row
                n,
                d[at : at + hi - lo],
                wind_rows.ctypes.data + at * wind_rows.itemsize,
                (wind_col, np.int64),
                _GRADING,
            )
        )

    threads.split(
        functools.partial(_by_block, piece, n), out.size, out.size * section.size, blocks
    )
    _check(status, "backward loop")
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
    blocks: int = 1,
) -> StateArray:
    """The loop of each sample ending at its own chainage (``own_end`` [m], (n,));
    ``starting_any`` per interval: some end lies in it, so every joined sample crosses it in
    ``shares``.  ``w`` and the samples' own arrays as :func:`backward`'s, in two shares on
    two threads."""
    out = np.array(w, dtype=F32)  # integrated in place
    rows = np.ascontiguousarray(a_rows, F32)
    n = rows.shape[1]
    d, u = np.ascontiguousarray(drag, F32), np.ascontiguousarray(winds, F32)
    ends = np.ascontiguousarray(own_end, np.float64)
    fixed = ((nodes, np.float64), (section, np.int64))
    status: list[int] = []

    def piece(lo: int, hi: int, at: int) -> None:
        size = hi - lo
        status.append(
            _call(
                "hp_backward_own_ends",
                size,
                out[lo:hi],
                section.size,
                *fixed,
                rows.ctypes.data + at * rows.itemsize,
                n,
                rows.shape[0],
                d[at : at + size],
                u[at : at + size],
                ends[at : at + size],
                (starting_any, np.bool_),
                shares.size,
                (shares, F32),
                _GRADING,
            )
        )

    threads.split(
        functools.partial(_by_block, piece, n), out.size, out.size * section.size, blocks
    )
    _check(status, "backward loop")
    return out


def _by_block(piece: Any, n: int, lo: int, hi: int) -> None:
    """``piece(a, b, at)`` for each block of n stacked samples that lo..hi meets: its part
    a..b of the stack, which is samples at..at + b - a of the block."""
    for block in range(lo // n, (hi - 1) // n + 1):
        a, b = max(lo, block * n), min(hi, (block + 1) * n)
        piece(a, b, a - block * n)


def _check(status: list[int], what: str) -> None:
    """Raise MemoryError where a share of the compiled ``what`` returned -1: it could not
    allocate its work arrays (the others return 0, or a count)."""
    if any(code < 0 for code in status):
        raise MemoryError(f"the compiled {what} could not allocate its work arrays")
