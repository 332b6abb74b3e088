"""Backward integration in distance: the speed each sample needs earlier to meet a target later.

The force balance of :mod:`~hump_predictor.physics.dynamics` in ``w = v^2``,
``dw/ds = 2 a(sqrt(w))``, has unique solutions for ``w > 0``, so the speed at a later
chainage is monotone in the speed at an earlier one, sample by sample.  Integrating from a
target ``w`` at the later chainage back to the earlier one therefore gives, per sample, the
exact earlier speed at which it meets the target: the inverse of the forward engine, with no
search loop.  Steps are the engine's shared grid (RK4 on the same nodes), graded towards the
target end, where ``w`` may be 0 (a cut that just reaches a point) and the drag term is not
smooth in ``w``.

``w`` is clipped at 0 after every step: where the backward solution would need a negative
``w``, the cut is pushed along there even from rest, so any speed > 0 will do at that point,
and the requirement further back is the one of reaching that point at all.  The cut must not
stop anywhere in between, and the clip keeps exactly that requirement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from hump_predictor.checks import InputError
from hump_predictor.physics import kernels
from hump_predictor.physics.arrays import FloatArray, StateArray
from hump_predictor.physics.dynamics import (
    DEFAULT_STEP_M,
    STATE_DTYPE,
    Coefficients,
    _levels,
    _rk4,
    acceleration,
    distance_grid,
)
from hump_predictor.physics.grading import REFINE_BACKWARD_RATIO, REFINE_FROM_REST_LEVEL
from hump_predictor.physics.profile import Profile

# Pieces towards the target end, as the engine grades the start of a run: h/2, ..., h/16.
_END_GRADING = (2, 4, 8, 16)


def backward_grid(
    profile: Profile, step_m: float, start_chainage_m: float, end_chainage_m: float
) -> tuple[FloatArray, NDArray[np.intp]]:
    """The nodes of a backward run from ``end_chainage_m`` to ``start_chainage_m``.

    The engine's grid from the start (:func:`~hump_predictor.physics.dynamics.distance_grid`)
    up to the end, the end added as a node, and the last interval graded into pieces
    h/2, h/4, h/8, h/16, h/16 towards the end.

    Parameters
    ----------
    profile : Profile
    step_m : float
        Largest step [m].
    start_chainage_m, end_chainage_m : float
        The earlier and the later chainage [m], start < end <= the last report chainage.

    Returns
    -------
    nodes : ndarray, shape (m + 1,)
        Chainages [m], increasing, from start to end.
    section : ndarray of int, shape (m,)
        Section index of each interval.
    """
    nodes, _ = distance_grid(profile, step_m, start_chainage_m)
    if not start_chainage_m < end_chainage_m <= nodes[-1]:
        raise InputError(
            "end_chainage_m",
            end_chainage_m,
            "m",
            f"a chainage in ({start_chainage_m:g}, {nodes[-1]:g}] m",
        )
    inside = nodes[nodes < end_chainage_m]
    left = float(inside[-1])
    h = end_chainage_m - left
    graded = [end_chainage_m - h / k for k in _END_GRADING]
    grid = np.concatenate((inside, graded, [end_chainage_m]))
    midpoints = 0.5 * (grid[:-1] + grid[1:])
    section: NDArray[np.intp] = np.asarray(profile.section_index(midpoints), dtype=np.intp)
    return grid, section


def integrate_backward(
    profile: Profile,
    coef: Coefficients,
    start_chainage_m: float,
    end_chainage_m: float,
    end_speed_mps: float | FloatArray,
    step_m: float = DEFAULT_STEP_M,
    wind_mps: FloatArray | None = None,
    wind_chainage_m: FloatArray | None = None,
    end_offsets_m: FloatArray | None = None,
    state_dtype: type[np.floating] = STATE_DTYPE,
) -> FloatArray:
    """The speed at ``start_chainage_m`` with which each sample meets its target at the end.

    Parameters
    ----------
    profile : Profile
        Sections and report chainages.
    coef : Coefficients
        The n samples' force balance on ``profile``
        (:func:`~hump_predictor.physics.dynamics.coefficients`, which sets the model level).
    start_chainage_m : float
        The earlier chainage [m] (a retarder's exit).
    end_chainage_m : float
        The later chainage [m] (the coupling point, or the next retarder), at most the
        last report chainage.
    end_speed_mps : float or ndarray, shape (n,) or (q, n)
        Target speed at the end [m/s], >= 0: a scalar, one per sample, or q targets per
        sample integrated together.  0 asks for the speed that just reaches the end.
    step_m : float
        Largest step [m], the engine's.
    wind_mps : ndarray, shape (n, k), optional
        Track-aligned wind by chainage [m/s], positive = tailwind: sample i meets
        ``wind_mps[i, j]`` from ``wind_chainage_m[j]`` on (piecewise constant; before the
        first chainage, the first value).  Default: each sample's constant
        ``coef.wind_mps``.
    wind_chainage_m : ndarray, shape (k,), optional
        Increasing chainages [m] of ``wind_mps``'s columns; required with it.
    end_offsets_m : ndarray, shape (n,), optional
        Each sample's own end, relative to ``end_chainage_m`` [m] (where each one couples):
        finite, the ends after ``start_chainage_m`` and within the profile.  Without it
        every sample ends at ``end_chainage_m``.
    state_dtype : numpy.float32 or numpy.float64
        Precision of the integrated w, as the forward engine's (float32: about 3e-7 m/s of
        rounding, far below the step's error; float64 for exact-solution checks).

    Returns
    -------
    ndarray, shape of ``end_speed_mps`` broadcast to (n,) or (q, n)
        Speed at the start [m/s], >= 0, float64.  0 where any speed > 0 meets the target.
    """
    target = np.asarray(end_speed_mps, dtype=np.float64)
    n = coef.drag.size
    shape = target.shape if target.ndim == 2 else (n,)
    target = np.broadcast_to(target, shape if target.ndim == 2 else (n,))
    if not np.all(np.isfinite(target)) or np.any(target < 0):
        raise InputError("end_speed_mps", float(np.min(target)), "m/s", "finite and >= 0")
    if state_dtype not in (np.float32, np.float64):
        raise InputError("state_dtype", state_dtype, "-", "numpy.float32 or numpy.float64")
    if end_offsets_m is not None:
        return _integrate_to_own_ends(
            profile,
            coef,
            start_chainage_m,
            end_chainage_m,
            target,
            step_m,
            end_offsets_m,
            state_dtype,
        )
    nodes, section = backward_grid(profile, step_m, start_chainage_m, end_chainage_m)
    q = target.shape[0] if target.ndim == 2 else 1
    if wind_mps is None:
        sample_winds = np.asarray(coef.wind_mps, dtype=np.float64)[None, :]  # (1, n)
        wind_col = np.zeros(section.size, dtype=np.intp)
    else:
        if wind_chainage_m is None or wind_mps.shape != (n, np.size(wind_chainage_m)):
            raise InputError(
                "wind_mps", np.shape(wind_mps), "m/s", "shape (n, k) with wind_chainage_m (k,)"
            )
        sample_winds = np.asarray(wind_mps, dtype=np.float64).T  # (k, n)
        found = np.searchsorted(np.asarray(wind_chainage_m), nodes[:-1], side="right") - 1
        wind_col = np.maximum(found, 0)
    w = (target**2).reshape(-1).astype(state_dtype)
    if kernels.enabled(state_dtype):  # the same loop, one pass a step, each target's block
        w = kernels.backward(
            w,
            nodes,
            section,
            _section_rows(coef, 1, state_dtype),
            coef.drag,
            sample_winds,
            wind_col,
            blocks=q,
        )
    else:  # the q targets' samples stacked: every per-sample array q times over
        drag = np.tile(coef.drag, q).astype(state_dtype)
        a_rows = _section_rows(coef, q, state_dtype)
        winds = np.tile(sample_winds, (1, q)).astype(state_dtype)
        floor = np.zeros_like(w)  # maximum's vectorised loop: against an array, not 0
        for j in range(section.size - 1, -1, -1):
            h = float(nodes[j] - nodes[j + 1])  # negative: from node j + 1 back to node j
            a_sec, wind = a_rows[section[j]], winds[wind_col[j]]
            a1 = acceleration(np.sqrt(w), a_sec, drag, wind)
            w = _refined(
                w, np.maximum(_rk4(w, a1, h, a_sec, drag, wind), floor), a1, h, a_sec, drag, wind
            )
    speed: FloatArray = np.sqrt(w.astype(np.float64)).reshape(shape)
    return speed


def _integrate_to_own_ends(
    profile: Profile,
    coef: Coefficients,
    start_chainage_m: float,
    end_chainage_m: float,
    target: FloatArray,
    step_m: float,
    end_offsets_m: FloatArray,
    state_dtype: type[np.floating],
) -> FloatArray:
    """:func:`integrate_backward` with each sample ending at its own chainage (constant
    wind per sample).  The grid runs to the furthest end; a sample joins the backward run
    at the interval holding its end, whose part before the end it crosses in the pieces
    h/2, h/4, h/8, h/16, h/16 towards the end, as the common end is graded."""
    n = coef.drag.size
    offsets = np.asarray(end_offsets_m, dtype=np.float64)
    ends = end_chainage_m + offsets
    if offsets.shape != (n,) or not np.all(np.isfinite(offsets)):
        raise InputError("end_offsets_m", offsets.shape, "m", f"{n} finite offsets")
    if np.any(ends <= start_chainage_m) or np.any(ends > profile.length_m):
        raise InputError(
            "end_offsets_m",
            float(offsets.min() if np.any(ends <= start_chainage_m) else offsets.max()),
            "m",
            f"ends in ({start_chainage_m:g}, {profile.length_m:g}] m",
        )
    furthest = float(ends.max())
    nodes, _ = distance_grid(profile, step_m, start_chainage_m)
    inside = nodes[nodes < furthest]
    beyond = np.arange(float(inside[-1]) + step_m, furthest, step_m)
    nodes = np.concatenate((inside, beyond, [furthest]))
    section = np.asarray(profile.section_index(0.5 * (nodes[:-1] + nodes[1:])), dtype=np.intp)
    q = target.shape[0] if target.ndim == 2 else 1
    w = (target**2).reshape(-1).astype(state_dtype)
    # from the end back: h/16, h/16, h/8, h/4, h/2 (the common end's grading, reversed)
    shares = np.array([1.0 / _END_GRADING[-1]] + [1.0 / k for k in reversed(_END_GRADING)])
    if kernels.enabled(state_dtype):  # the same loop, one pass a piece, each target's block
        # the intervals some sample's end lies strictly inside: nodes[j] < end < nodes[j + 1]
        above = np.searchsorted(nodes, ends)  # nodes[above - 1] < end <= nodes[above]
        inside = nodes[np.minimum(above, nodes.size - 1)] != ends
        starting_any = np.zeros(section.size, dtype=np.bool_)
        starting_any[above[inside] - 1] = True
        w = kernels.backward_own_ends(
            w,
            nodes,
            section,
            _section_rows(coef, 1, state_dtype),
            coef.drag,
            coef.wind_mps,
            ends,
            starting_any,
            shares.astype(state_dtype),
            q,
        )
    else:  # the q targets' samples stacked: every per-sample array q times over
        drag = np.tile(coef.drag, q).astype(state_dtype)
        winds = np.tile(coef.wind_mps, q).astype(state_dtype)
        a_rows = _section_rows(coef, q, state_dtype)
        own_end = np.tile(ends, q)
        floor = np.zeros_like(w)  # maximum's vectorised loop: against an array, not 0
        for j in range(section.size - 1, -1, -1):
            left, right = float(nodes[j]), float(nodes[j + 1])
            joined = own_end > left
            if not joined.any():
                continue
            a_sec = a_rows[section[j]]
            starting = joined & (own_end < right)
            everyone = bool(joined.all())
            h: StateArray | np.floating = state_dtype(left - right)  # <= 0: backwards
            if not everyone or starting.any():  # each sample from its own end
                h = np.where(joined, left - np.minimum(own_end, right), 0.0).astype(state_dtype)
            pieces = shares if starting.any() else np.array([1.0])
            for share in pieces:  # graded towards each joining sample's end
                dh = h * state_dtype(share)
                a1 = acceleration(np.sqrt(w), a_sec, drag, winds)
                step = np.maximum(_rk4(w, a1, dh, a_sec, drag, winds), floor)
                step = _refined(w, step, a1, dh, a_sec, drag, winds, joined)
                w = step if everyone else np.where(joined, step, w)
    speed: FloatArray = np.sqrt(w.astype(np.float64)).reshape(
        target.shape if target.ndim == 2 else (n,)
    )
    return speed


def _refined(
    w: StateArray,
    w_step: StateArray,
    a1: StateArray,
    h: float | np.floating | StateArray,
    a_static: StateArray,
    drag: StateArray,
    wind: StateArray,
    joined: NDArray[np.bool_] | None = None,
) -> StateArray:
    """``w_step``, the backward step of ``h`` [m] (< 0) from ``w`` [m^2/s^2], redone in
    graded pieces for the samples that crawl in it, as the forward engine refines them.

    Forwards, such a cut's w falls from ``w_step`` to ``w`` over the step, fast against
    ``w`` (``w_step > REFINE_BACKWARD_RATIO * w``: sqrt(w) is not smooth near 0); it is
    redone from the step's later end in the forward engine's pieces, reversed: h/2**L,
    h/2**L, h/2**(L-1), ..., h/2, with L from
    :func:`~hump_predictor.physics.dynamics._levels` (the finest where w = 0 at the later
    end: a cut that just gets there), w clipped at 0 after each.  ``a1`` is
    the acceleration at ``w`` [m/s^2]; ``a_static`` [m/s^2], ``drag`` [1/m], ``wind`` [m/s]
    and ``joined`` (the samples in the run; default all) shape (m,); ``h`` a scalar or
    shape (m,).  Returns w at the step's earlier end, shape (m,).
    """
    crawling = w_step > REFINE_BACKWARD_RATIO * w
    if joined is not None:
        crawling &= joined
    idx = np.flatnonzero(crawling)
    if not idx.size:
        return w_step
    levels = _levels(w_step[idx], w[idx])
    levels[w[idx] <= 0.0] = REFINE_FROM_REST_LEVEL  # from w = 0: sqrt(w) least smooth
    h_idx = np.broadcast_to(np.asarray(h), w.shape)[idx].astype(np.float64)
    x, a_i, d_i, u_i = w[idx], a_static[idx], drag[idx], wind[idx]
    first, floor = a1[idx], np.zeros(idx.size, dtype=w.dtype)
    for i in range(int(levels.max()) + 1):
        active = levels >= i  # L + 1 pieces
        hs = (h_idx * 0.5 ** (levels - max(i - 1, 0))).astype(w.dtype)
        a_now = first if i == 0 else acceleration(np.sqrt(x), a_i, d_i, u_i)
        x = np.where(active, np.maximum(_rk4(x, a_now, hs, a_i, d_i, u_i), floor), x)
    w_step[idx] = x  # w_step is the caller's own new array
    return w_step


def _section_rows(coef: Coefficients, q: int, state_dtype: type[np.floating]) -> StateArray:
    """``coef.a_static`` a row per section in the state's dtype, each row the n samples'
    values q times over [m/s^2], shape (n_sections, q n): the row read for an interval."""
    rows: StateArray = np.ascontiguousarray(
        np.tile(np.asarray(coef.a_static.T, dtype=state_dtype), (1, q))
    )
    return rows
