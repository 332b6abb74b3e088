"""The force balance of the seed paper and the two integrators built on it.

Eq. 1-4 of the paper, with ``sin(alpha) ~= i`` and ``cos(alpha) ~= 1``::

    m (1 + kappa) dv/dt = m g (i - f_eq - f_extra) - 1/2 rho C_D A (v - u_w)|v - u_w|
    ds/dt = v

Dividing by the effective mass gives ``dv/dt = a_static - d (v - u_w)|v - u_w|``
with ``a_static = g (i - f) / (1 + kappa)`` [m/s^2] (piecewise constant along
the profile) and ``d = rho C_D A / (2 m (1 + kappa))`` [1/m].  Both integrators
call :func:`acceleration`, the only implementation of that balance.

Methods
-------
``accurate`` (default), :func:`integrate_distance`
    Classical RK4 on ``w = v^2`` in distance, ``dw/ds = 2 a``, on a grid shared
    by all samples.  Every section boundary and report chainage is a grid node,
    so the piecewise-constant gradient never falls inside a step (where RK4
    would drop to first order) and outputs need no interpolation.  ``w`` is
    smooth where ``v`` is not (near release), and the time ``dt = ds / v`` is
    integrated by a quadrature that is exact when ``w`` is linear in ``s``,
    so a slow release does not spoil travel times.
``paper``, :func:`integrate_time`
    The paper's explicit time-stepping: velocity first, then position with the
    new velocity (semi-implicit Euler), ``dt = 0.01 s``; states at report
    chainages are linearly interpolated between the two states around them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hump_predictor.checks import InputError, in_range
from hump_predictor.physics import kernels
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray, StateArray
from hump_predictor.physics.grading import REFINE_MAX_PIECES, REFINE_PER_SCALE
from hump_predictor.physics.inputs import MAX_SPEED_MPS, ModelLevel, SampleSet
from hump_predictor.physics.profile import Profile

DEFAULT_STEP_M = 20.0
# The accurate method carries its state in single precision by default: over a default
# grid (~25 steps) the rounding (~1e-6 m/s) is far below the 1e-4 m/s bar, and numpy's
# ufuncs run 1.5-3x faster on float32.  Times are summed in float64.  A fine-step
# reference needs float64: over 1,000+ steps float32 rounding accumulates to ~1e-4 m/s.
STATE_DTYPE = np.float32
DEFAULT_DT_S = 0.01
DEFAULT_MAX_TIME_S = 3600.0
# The first steps after release are graded, h_max / 2**k, so the drag term,
# which is not smooth in w at v -> 0, is resolved while v is small.
_START_GRADING = (16, 8, 4, 2)

# A retarder's exit: one speed [m/s] for every sample, or a rule that gives each sample's
# exit speed [m/s] from its entry speed [m/s] and time since release [s] (shape (n,), NaN
# for a sample that has stopped), never above the entry speed: the advice (service.advice)
# chooses it from the entry speeds.
SpeedCap = float | Callable[[FloatArray, FloatArray], FloatArray]


@dataclass(frozen=True)
class Coefficients:
    """Per-sample coefficients of the force balance.

    Attributes
    ----------
    a_static : ndarray, shape (n, n_sections)
        Gravity minus mechanical resistance per unit effective mass [m/s^2]; stored a row
        per section (``a_static.T`` is C-contiguous), the layout the engines read.
    drag : ndarray, shape (n,)
        Aerodynamic coefficient d = rho C_D A / (2 m (1 + kappa)) [1/m].
    wind_mps : ndarray, shape (n,)
        Track-aligned wind u_w [m/s], positive = tailwind.
    """

    a_static: FloatArray
    drag: FloatArray
    wind_mps: FloatArray


def coefficients(
    profile: Profile,
    samples: SampleSet,
    level: ModelLevel,
    gravity_mps2: float,
    sections: IndexArray | None = None,
) -> Coefficients:
    """Reduce validated inputs to the coefficients of the force balance.

    Parameters
    ----------
    profile : Profile
        Sections and their gradients.
    samples : SampleSet
        Per-sample inputs, n samples.
    level : ModelLevel
        IDEAL drops resistance, rotating inertia and drag; CONSTANT drops drag.
    gravity_mps2 : float
        g [m/s^2].
    sections : ndarray of int, optional
        Only these sections' columns of ``a_static`` (in this order); default all.

    Returns
    -------
    Coefficients
        ``a_static`` shape (n, n_sections) (or (n, len(sections))), ``drag`` and
        ``wind_mps`` shape (n,).
    """
    # a pure function of its arguments, asked for again by the advice, the run and the
    # shift of one ensemble: kept with the samples (a new sample set, a new memo), for the
    # same profile object; the arrays kept are read-only, so no caller can change them
    key = (level, float(gravity_mps2), None if sections is None else tuple(np.ravel(sections)))
    memo: dict[Any, tuple[Profile, Coefficients]] = samples.__dict__.setdefault(
        "_coefficients", {}
    )
    kept = memo.get(key)
    if kept is not None and kept[0] is profile:
        return kept[1]
    coef = _coefficients(profile, samples, level, gravity_mps2, sections)
    for array in (coef.a_static, coef.drag, coef.wind_mps):
        array.flags.writeable = False
    memo[key] = (profile, coef)
    return coef


def _coefficients(
    profile: Profile,
    samples: SampleSet,
    level: ModelLevel,
    gravity_mps2: float,
    sections: IndexArray | None,
) -> Coefficients:
    """:func:`coefficients`, computed."""
    chosen = slice(None) if sections is None else sections
    # Computed a row per section, in place: the engines read a_static one section at a time,
    # and each element's float64 operations are those of the (n, n_sections) formula.
    rows = profile.gradient_ratio[chosen, None] + samples.gradient_offset_permille / 1000.0
    if level is ModelLevel.IDEAL:
        n = samples.size
        rows *= gravity_mps2
        return Coefficients(a_static=rows.T, drag=np.zeros(n), wind_mps=np.zeros(n))
    inertia = 1.0 + samples.kappa
    rows -= samples.resistance_permille / 1000.0 + profile.extra_resistance_ratio[chosen, None]
    rows *= gravity_mps2
    rows /= inertia
    if level is ModelLevel.CONSTANT:
        drag = np.zeros(samples.size)
    else:
        drag = (
            0.5
            * samples.air_density_kgpm3
            * samples.drag_coefficient
            * samples.frontal_area_m2
            / (samples.mass_kg * inertia)
        )
    return Coefficients(a_static=rows.T, drag=drag, wind_mps=samples.wind_mps.copy())


def acceleration(
    speed_mps: StateArray, a_static: StateArray, drag: StateArray, wind_mps: StateArray
) -> StateArray:
    """The force balance, Eq. 1 divided by the effective mass.

    Parameters
    ----------
    speed_mps : ndarray, shape (n,)
        Cut speed v [m/s].
    a_static : ndarray, shape (n,)
        Gravity minus resistance per unit effective mass on the current section [m/s^2].
    drag : ndarray, shape (n,)
        Aerodynamic coefficient d [1/m].
    wind_mps : ndarray, shape (n,)
        Track-aligned wind u_w [m/s], positive = tailwind.

    Returns
    -------
    ndarray, shape (n,)
        dv/dt [m/s^2].  The signed product keeps the drag direction: a tailwind
        faster than the cut pushes it, with no jump at v = u_w.
    """
    relative = speed_mps - wind_mps
    if not isinstance(relative, np.ndarray):  # scalars
        return a_static - drag * relative * np.abs(relative)
    # the same operations in two temporaries rather than five: each new array costs time
    term = drag * relative
    term *= np.abs(relative, out=relative)
    if term.dtype != getattr(a_static, "dtype", None) or term.shape != np.shape(a_static):
        return a_static - term
    return np.subtract(a_static, term, out=term)


class WindPath(Protocol):
    """A track wind that changes during the roll, sample by sample.

    The accurate method holds the wind constant over each grid step; after a step it asks
    for the wind of the next one, given the time each sample took.
    """

    def initial(self) -> FloatArray:
        """The wind over the first step [m/s], positive = tailwind, shape (n,)."""
        ...

    def advance(self, wind_mps: FloatArray, time_s: FloatArray, dt_s: FloatArray) -> FloatArray:
        """The wind over the next step [m/s], shape (n,).

        ``wind_mps`` is the wind over the step just taken [m/s], ``time_s`` the time since
        release reached [s] and ``dt_s`` the step's time [s] (0 for a stopped sample), all
        shape (n,).
        """
        ...


@runtime_checkable
class OUPath(WindPath, Protocol):
    """A wind path that is an Ornstein-Uhlenbeck process around each sample's mean
    (:class:`~hump_predictor.uncertainty.wind_process.OrnsteinUhlenbeck`): the compiled run
    advances it itself, with the normals :meth:`advance` would draw, and the same
    arithmetic (its decay from :func:`~hump_predictor.physics.exponential.exp_nonpositive`).
    """

    base_mps: FloatArray  # each sample's mean wind [m/s], shape (n,)
    sigma_mps: float  # the fluctuation's standard deviation [m/s]
    time_scale_s: float  # its integral time scale [s]

    def normals(self, steps: int) -> FloatArray:
        """The standard normals of the next ``steps`` calls of :meth:`advance`, shape
        (steps, n), drawn from the same stream in the same order."""
        ...


@dataclass(frozen=True)
class History:
    """States along the run, one column per grid node or time step.

    Attributes
    ----------
    time_s, chainage_m, speed_mps, acceleration_mps2 : ndarray, shape (n, n_nodes)
        Elapsed time [s], position [m], speed [m/s] and dv/dt [m/s^2].  A sample
        that has stopped keeps its last state.  Speed and acceleration are in the
        integrated state's precision (float32 from the accurate method by default),
        time and position in float64.
    wind_mps : ndarray, shape (n, n_nodes), or None
        Track wind over the step that starts at each node [m/s] (the last node: the wind
        there), when the run had a :class:`WindPath`.
    """

    time_s: FloatArray
    chainage_m: FloatArray
    speed_mps: StateArray
    acceleration_mps2: StateArray
    wind_mps: StateArray | None = None


@dataclass(frozen=True)
class EnsembleRun:
    """States of n samples at the profile's k report chainages.

    Attributes
    ----------
    chainage_m : ndarray, shape (k,)
        Report chainages [m].
    speed_mps : ndarray, shape (n, k)
        Speed at each chainage [m/s]; NaN where the sample did not arrive.
    time_s : ndarray, shape (n, k)
        Time after release [s]; NaN where the sample did not arrive.
    arrived : ndarray of bool, shape (n, k)
        Whether the sample reached each chainage.
    stop_chainage_m : ndarray, shape (n,)
        Where a sample stopped [m]; NaN if it reached the end of the profile.
    mass_kg : ndarray, shape (n,)
        Sample masses [kg], for the energies.
    history : History or None
        Full states, when requested.
    wind_mps : ndarray, shape (n, k), or None
        Track wind each sample met at each chainage [m/s] (the wind of the step that
        follows it, NaN where it did not arrive), when the run had a :class:`WindPath`: the
        state an onward run from that chainage continues from.
    """

    chainage_m: FloatArray
    speed_mps: FloatArray
    time_s: FloatArray
    arrived: BoolArray
    stop_chainage_m: FloatArray
    mass_kg: FloatArray
    history: History | None = None
    wind_mps: FloatArray | None = None

    @property
    def energy_j(self) -> FloatArray:
        """Translational kinetic energy 1/2 m v^2 at each chainage [J], shape (n, k)."""
        energy: FloatArray = self.speed_mps**2
        if energy.dtype != np.result_type(energy, self.mass_kg):  # the product's dtype
            return 0.5 * self.mass_kg[:, None] * energy
        energy *= 0.5 * self.mass_kg[:, None]  # in place: a second (n, k) array costs 10x
        return energy


def distance_grid(
    profile: Profile, step_m: float, start_chainage_m: float = 0.0
) -> tuple[FloatArray, IndexArray]:
    """The shared integration grid of the accurate method.

    Parameters
    ----------
    profile : Profile
        Sections and report chainages.
    step_m : float
        Largest step h_max [m], > 0.
    start_chainage_m : float
        Where integration starts [m], in [0, profile length).

    Returns
    -------
    nodes : ndarray, shape (m + 1,)
        Grid chainages [m] from the start to the last report chainage; contains
        every section boundary and report chainage in between.
    section : ndarray of int, shape (m,)
        Section index of each interval.
    """
    step = in_range("step_m", step_m, "m", 0.0, 100.0, low_open=True)
    start = in_range("start_chainage_m", start_chainage_m, "m", 0.0, profile.length_m)
    last = float(profile.chainage_m[-1])
    if start >= last:
        raise InputError(
            "start_chainage_m",
            start_chainage_m,
            "m",
            f"a position before the last report chainage {last:g} m",
        )
    # nothing beyond the last report chainage is needed
    breaks = np.union1d(profile.boundaries_m, profile.chainage_m)
    breaks = breaks[breaks <= profile.chainage_m[-1]]
    breaks = np.concatenate(([start], breaks[breaks > start]))
    graded = start + np.cumsum([step / k for k in _START_GRADING])
    head = graded[graded < breaks[1] - 1e-9 * step]  # the graded steps off the start
    lefts, rights = breaks[:-1].copy(), breaks[1:]
    if head.size:
        lefts[0] = head[-1]
    # each piece in equal steps of at most h: numpy.linspace(left, right, count + 1)[1:] of
    # every piece at once, with its arithmetic (i * (delta / count) + left, the end exact)
    counts = np.maximum(np.ceil((rights - lefts) / step - 1e-9).astype(np.intp), 1)
    ends = np.cumsum(counts)
    i = (np.arange(ends[-1]) - np.repeat(ends - counts, counts) + 1).astype(np.float64)
    body = i * np.repeat((rights - lefts) / counts, counts) + np.repeat(lefts, counts)
    body[ends - 1] = rights
    grid = np.concatenate(([start], head, body))
    midpoints = 0.5 * (grid[:-1] + grid[1:])
    return grid, profile.section_index(midpoints)


def integrate_distance(
    profile: Profile,
    samples: SampleSet,
    level: ModelLevel = ModelLevel.WIND,
    gravity_mps2: float = 9.81,
    step_m: float = DEFAULT_STEP_M,
    keep_history: bool = False,
    start_chainage_m: float = 0.0,
    start_time_s: float | FloatArray = 0.0,
    speed_caps_mps: Mapping[int, SpeedCap] | None = None,
    state_dtype: type[np.floating] = STATE_DTYPE,
    wind_path: WindPath | None = None,
) -> EnsembleRun:
    """Integrate all samples at once over the profile (the accurate method).

    Parameters
    ----------
    profile : Profile
        Sections and report chainages.
    samples : SampleSet
        n validated samples.
    level : ModelLevel
        Which terms of the force balance to keep.
    gravity_mps2 : float
        g [m/s^2].
    step_m : float
        Largest distance step [m]; the default meets 1e-4 m/s against a
        converged reference (see the tests and the benchmark).
    keep_history : bool
        Also return the states at every grid node.
    start_chainage_m : float
        Where the samples are [m]; ``samples.release_speed_mps`` is their speed
        there.  0 (the release point) unless restarting from a measurement.
        Must lie before the last report chainage.
    start_time_s : float or ndarray, shape (n,)
        Time since release at the start [s].
    speed_caps_mps : mapping of int to SpeedCap, optional
        Retarders modelled as bringing a faster cut to a target speed: report
        chainage index -> exit speed [m/s], or a rule giving each sample's exit
        speed from its entry speed (:data:`SpeedCap`).  The speed reported at that
        chainage is the entry speed; the cut leaves it at min(v, cap).  A start
        at a retarder's chainage starts from its exit.
    state_dtype : numpy.float32 or numpy.float64
        Precision of the integrated state; see STATE_DTYPE.  float64 for
        references at fine steps.
    wind_path : WindPath, optional
        A wind that changes during the roll: constant over each grid step, the next step's
        from :meth:`WindPath.advance` with each sample's time.  It replaces
        ``samples.wind_mps``; without it each sample's wind is that constant (the result
        is then exactly what it was before wind paths existed).  The run then records the
        wind met at each chainage (``wind_mps``) and, with ``keep_history``, at each node.

    Returns
    -------
    EnsembleRun
        A stall is a result: ``arrived`` is False from the stop onwards and
        ``stop_chainage_m`` says where.  Report chainages at or before the
        start are not integrated: NaN and ``arrived`` False.
    """
    if state_dtype not in (np.float32, np.float64):
        raise InputError("state_dtype", state_dtype, "-", "numpy.float32 or numpy.float64")
    coef = coefficients(profile, samples, level, gravity_mps2)
    nodes, section = distance_grid(profile, step_m, start_chainage_m)
    ahead = profile.chainage_m > nodes[0]
    report = np.searchsorted(nodes, profile.chainage_m[ahead])
    n, k = samples.size, report.size
    skipped_cols = int((~ahead).sum())
    # written in place, the columns at or before the start left NaN
    speed_out = np.full((n, skipped_cols + k), np.nan)
    time_out = np.full((n, skipped_cols + k), np.nan)
    stop = np.full(n, np.nan)
    moving = np.ones(n, dtype=bool)
    drag = coef.drag.astype(state_dtype)
    wind = coef.wind_mps.astype(state_dtype)
    if wind_path is not None:
        wind = np.asarray(wind_path.initial(), dtype=state_dtype)
    wind_out = np.full((n, skipped_cols + k), np.nan) if wind_path is not None else None
    a_static = np.ascontiguousarray(coef.a_static.T, dtype=state_dtype)  # a row per section

    def accel(w: StateArray, a_static: StateArray) -> tuple[StateArray, StateArray]:
        v = np.sqrt(np.maximum(w, 0.0))
        return v, acceleration(v, a_static, drag, wind)

    w = (samples.release_speed_mps**2).astype(state_dtype)
    t = np.broadcast_to(np.asarray(start_time_s, dtype=float), (n,)).copy()
    caps: dict[int, SpeedCap] = {}  # output column -> exit speed [m/s] or its rule
    for index, cap in (speed_caps_mps or {}).items():
        limit = (
            cap
            if callable(cap)
            else in_range(f"speed_caps_mps[{index}]", cap, "m/s", 0.0, MAX_SPEED_MPS)
        )
        if index >= skipped_cols:
            caps[index - skipped_cols] = limit
        elif profile.chainage_m[index] == nodes[0]:  # starting at a retarder: leave it
            w = np.minimum(w, _exit_w(limit, w, t))
    v, a1 = accel(w, a_static[section[0]])
    hist: list[tuple[FloatArray, StateArray, StateArray]] = (
        [(t.copy(), v, a1)] if keep_history else []
    )
    winds = [wind] if keep_history and wind_path is not None else []
    current = section[0]
    a_sec = a_static[current]
    out_col = 0
    all_moving = True
    compiled = kernels.enabled(state_dtype)

    def columns(
        node: int, col: int, w: StateArray, v: StateArray, a1: StateArray
    ) -> tuple[int, StateArray, StateArray, StateArray]:
        # the report columns at grid node ``node`` from ``col`` on, written; at a retarder,
        # the cut leaves at its exit speed (the time, wind and section are the loop's now)
        while col < k and report[col] == node:
            out = skipped_cols + col
            speed_out[:, out] = np.where(moving, v, np.nan)
            time_out[:, out] = np.where(moving, t, np.nan)
            if wind_out is not None:
                wind_out[:, out] = np.where(moving, wind, np.nan)
            if col in caps:
                w = np.minimum(w, _exit_w(caps[col], np.where(moving, w, np.nan), t))
                v, a1 = accel(w, a_sec)
            col += 1
        return col, w, v, a1

    # the compiled run takes whole stretches between retarders; a wind path of another kind,
    # or a history, steps here
    ou_path = wind_path if isinstance(wind_path, OUPath) else None
    whole = compiled and not keep_history and (wind_path is None or ou_path is not None)
    ends = sorted({int(report[c]) for c in caps if c < k} | {nodes.size - 1}) if whole else []
    j0 = 0
    with np.errstate(invalid="ignore", divide="ignore"):
        for end in ends:  # each stretch in one call, then its last node's columns here
            state = kernels.RunState(w, v, a1, wind, t, moving, stop)
            outputs = kernels.RunOutputs(
                speed_out, time_out, wind_out, skipped_cols + out_col, report[out_col:]
            )
            ou = None
            if ou_path is not None:
                ou = kernels.OUSteps(
                    np.asarray(ou_path.base_mps, dtype=np.float64),
                    float(ou_path.sigma_mps),
                    float(ou_path.time_scale_s),
                    ou_path.normals(end - j0),
                )
            kernels.forward_run(
                state, j0, end, nodes, section, a_static, current, drag, outputs, ou
            )
            current = section[end - 1]
            a_sec = a_static[current]
            out_col, w, v, a1 = columns(end, int(np.searchsorted(report, end)), w, v, a1)
            j0 = end
        for j in range(nodes.size - 1) if not whole else ():
            h = float(nodes[j + 1] - nodes[j])
            if section[j] != current:
                current = section[j]
                a_sec = a_static[current]
                v, a1 = accel(w, a_sec)
            if compiled:  # the same step, the refined samples' too, in one call
                w_new, v_new, a_end, dt, t, stopped = kernels.forward_step(
                    w, a1, v, h, nodes[j], a_sec, drag, wind, moving, t, stop
                )
                all_moving = all_moving and not stopped
            else:
                w_new, v_new, a_end, dt, t, all_moving = _step(
                    w, a1, v, h, nodes[j], a_sec, drag, wind, moving, t, stop, all_moving
                )
            w, v, a1 = w_new, v_new, a_end
            if keep_history:
                hist.append((t.copy(), v, a_end))
            if wind_path is not None:  # the next step's wind, after this step's time
                taken = np.asarray(dt if all_moving else np.where(moving, dt, 0.0), dtype=float)
                wind = np.asarray(wind_path.advance(wind, t, taken), dtype=state_dtype)
                v, a1 = accel(w, a_sec)
                if keep_history:
                    winds.append(wind)
            out_col, w, v, a1 = columns(j + 1, out_col, w, v, a1)
    history = None
    if keep_history:
        times, speeds, accs = (np.stack(col, axis=1) for col in zip(*hist, strict=True))
        history = History(
            time_s=times,
            chainage_m=np.broadcast_to(nodes, times.shape).copy(),
            speed_mps=speeds,
            acceleration_mps2=accs,
            wind_mps=np.stack(winds, axis=1) if winds else None,
        )
    return EnsembleRun(
        chainage_m=profile.chainage_m,
        speed_mps=speed_out,
        time_s=time_out,
        arrived=np.isfinite(speed_out),
        stop_chainage_m=stop,
        mass_kg=np.asarray(samples.mass_kg, dtype=float),
        history=history,
        wind_mps=wind_out,
    )


def _step(
    w: StateArray,
    a1: StateArray,
    v: StateArray,
    h: float,
    start_m: float,
    a_sec: StateArray,
    drag: StateArray,
    wind: StateArray,
    moving: BoolArray,
    t: FloatArray,
    stop: FloatArray,
    all_moving: bool,
) -> tuple[StateArray, StateArray, StateArray, StateArray, FloatArray, bool]:
    """One grid step of ``h`` [m] from ``start_m`` [m] for every sample: w [m^2/s^2], v [m/s]
    and a [m/s^2] at its end, its time [s], the time since release ``t`` [s] after it (where
    still moving), and whether every sample still moves; ``moving`` and ``stop`` [m] are
    updated in place for the samples that stop in it.  The numpy path of
    :func:`~hump_predictor.physics.kernels.forward_step`."""
    w_new = _rk4(w, a1, h, a_sec, drag, wind)
    # a cut slowing to a crawl or a stop: sqrt(w) is not smooth there, so its step is split
    # so that each piece is short against the distance w takes to vanish
    idx = np.flatnonzero(moving & (REFINE_PER_SCALE * (w - w_new) > w_new))
    fine: tuple[IndexArray, StateArray] | None = None  # refined samples, their dt
    if idx.size:
        # one call for every refinement level; each sample's sub-steps use only its own
        # values and level, so a sample's result never depends on its batch
        w_end, dt_fine, stop_fine, still = _sub_steps(
            w[idx],
            a1[idx],
            h,
            a_sec[idx],
            drag[idx],
            wind[idx],
            start_m,
            _levels(w[idx], w_new[idx]),
        )
        w_new[idx] = w_end
        fine = (idx, dt_fine)
        if not still.all():
            stop[idx] = np.where(still, stop[idx], stop_fine)
            moving[idx] &= still
            all_moving = False
    if not all_moving:
        w_new = np.where(moving, w_new, 0.0)
    v_new = np.sqrt(np.maximum(w_new, 0.0))
    a_end = acceleration(v_new, a_sec, drag, wind)
    dt = _step_time(h, w, w_new, v, v_new, a1, a_end)
    if fine is not None:
        dt[fine[0]] = fine[1]
    t = t + dt if all_moving else np.where(moving, t + dt, t)
    return w_new, v_new, a_end, dt, t, all_moving


def _exit_w(cap: SpeedCap, w: StateArray, time_s: FloatArray) -> StateArray:
    """w = v^2 [m^2/s^2] at a retarder's exit from ``w`` at its entry, shape (n,) (NaN for
    stopped samples, which stay at 0), reached at ``time_s`` [s] after release; the cap is a
    speed [m/s] or a rule (SpeedCap)."""
    if not callable(cap):
        return np.full_like(w, cap**2)
    exit_mps = np.asarray(cap(np.sqrt(w.astype(np.float64)), time_s), dtype=np.float64)
    return np.nan_to_num(np.square(exit_mps), nan=0.0).astype(w.dtype)


def _rk4(
    w: StateArray,
    a1: StateArray,
    h: float | np.floating | StateArray,
    a_static: StateArray,
    drag: StateArray,
    wind: StateArray,
) -> StateArray:
    """One classical RK4 step of dw/ds = 2 a(sqrt(w)) from ``w`` [m^2/s^2] over ``h`` [m].

    ``a1`` is the acceleration at the start [m/s^2]; stages clip w at 0.  ``a_static``
    [m/s^2], ``drag`` [1/m] and ``wind`` [m/s] as in :func:`acceleration`; arrays of
    shape (n,), and ``h`` a scalar (a Python float, or one of the state's dtype) or shape
    (n,).  Returns w at the end, shape (n,).
    """

    # numpy's maximum takes its vectorised loop against an array, 3-4x faster than against
    # the scalar 0 (the same values)
    floor = np.zeros_like(w)

    def accel(x: StateArray) -> StateArray:  # x: the stage's own temporary, reused
        return acceleration(np.sqrt(np.maximum(x, floor, out=x), out=x), a_static, drag, wind)

    # w + h * a1 and so on, each stage in one temporary (the arrays share the state's dtype)
    stage = h * a1
    stage += w
    a2 = accel(stage)
    stage = h * a2
    stage += w
    a3 = accel(stage)
    stage = (2.0 * h) * a3
    stage += w
    a4 = accel(stage)
    total = a2  # a1 + 2.0 * (a2 + a3) + a4, in that order, in a2's array
    total += a3
    total *= 2.0
    total += a1
    total += a4
    total *= h / 3.0
    total += w
    return total


def _levels(w0: StateArray, w1: StateArray) -> IndexArray:
    """Refinement levels L of crawling cuts whose w falls from ``w0`` to ``w1`` [m^2/s^2].

    As fine as 2**L equal pieces, with 2**L <= REFINE_MAX_PIECES: REFINE_PER_SCALE pieces
    per distance over which w would vanish at the step's mean rate, (w0 - w1) / w1 of them
    per step; L = 2 for a cut that stops in the step, which places the stop.
    ``w0`` and ``w1`` have shape (m,); returns L [-], integers in
    [1, log2(REFINE_MAX_PIECES)], shape (m,).
    """
    with np.errstate(divide="ignore"):
        need = REFINE_PER_SCALE * (w0 - w1) / np.maximum(w1, 0.0)
    pieces = np.clip(np.ceil(need), 2, REFINE_MAX_PIECES)
    levels: IndexArray = np.ceil(np.log2(pieces)).astype(np.intp)
    levels[w1 <= 0.0] = 2
    return levels


def _sub_steps(
    w: StateArray,
    a1: StateArray,
    h: float,
    a_static: StateArray,
    drag: StateArray,
    wind: StateArray,
    start_m: float,
    levels: IndexArray,
) -> tuple[StateArray, StateArray, StateArray, BoolArray]:
    """Cross one grid step of ``h`` [m] from ``start_m`` [m] in graded pieces.

    Sample i, at ``levels[i]`` = L, takes pieces h/2, h/4, ..., h/2**L, h/2**L: as fine
    as 2**L equal pieces at the end of the step, where a slowing cut's w is smallest, in
    L + 1 pieces.  All samples advance together; a sample whose pieces are
    done, or that has stopped, is held.

    Parameters
    ----------
    w : ndarray, shape (m,)
        w = v^2 at the start of the step [m^2/s^2].
    a1 : ndarray, shape (m,)
        Acceleration at the start [m/s^2].
    h : float
        Step length [m].
    a_static, drag, wind : ndarray, shape (m,)
        As in :func:`acceleration` [m/s^2], [1/m], [m/s].
    start_m : float
        Chainage of the step's start [m].
    levels : ndarray of int, shape (m,)
        Refinement level L of each sample, from :func:`_levels`.

    Returns
    -------
    w_end : ndarray, shape (m,)
        w at the end of the step [m^2/s^2]; 0 where the cut stopped.
    dt : ndarray, shape (m,)
        Time taken [s] (until the stop, for stopped cuts).
    stop : ndarray, shape (m,)
        Where the cut stopped [m]; NaN if it did not.
    moving : ndarray of bool, shape (m,)
        Still moving at the end of the step.
    """
    pieces = levels + 1
    dt = np.zeros_like(w)
    stop = np.full_like(w, np.nan)
    moving = np.ones(w.shape, dtype=bool)
    v = np.sqrt(w)
    for i in range(int(pieces.max())):
        active = moving & (pieces > i)
        hs = np.where(pieces - 1 > i, h * 0.5 ** (i + 1), h * 0.5**i).astype(w.dtype)
        w_new = _rk4(w, a1, hs, a_static, drag, wind)
        stopped = active & (w_new <= 0.0)
        if stopped.any():
            frac = np.clip(w / (w - w_new), 0.0, 1.0)
            # the chainage in float64 (as the compiled loop's), the piece's share in float32
            at_m = np.float64(start_m + h * (1.0 - 0.5**i))
            stop = np.where(stopped, at_m + frac * hs, stop)
            moving &= ~stopped
            active &= ~stopped
        w_new = np.where(active, w_new, np.where(stopped, 0.0, w))
        v_new = np.sqrt(w_new)
        a_end = acceleration(v_new, a_static, drag, wind)
        dt += np.where(active, _step_time(hs, w, w_new, v, v_new, a1, a_end), 0.0)
        w, v, a1 = w_new, v_new, a_end
    return w, dt, stop, moving


def _step_time(
    h: float | StateArray,
    w0: StateArray,
    w1: StateArray,
    v0: StateArray,
    v1: StateArray,
    a0: StateArray,
    a1: StateArray,
) -> StateArray:
    """Time to cover one step of length ``h`` [m], the integral of ds / sqrt(w(s)) [s].

    ``w`` is the cubic Hermite interpolant of the end values ``w0``, ``w1``
    [m^2/s^2] (speeds ``v0``, ``v1`` [m/s]) and slopes ``2 a0``, ``2 a1``
    (``a`` in [m/s^2]).  Substituting y = sqrt(L(s)), with L the linear
    interpolant, removes the 1/sqrt singularity of a slow cut and leaves
    ``2 h / (v0 + v1)`` times the integral over [0, 1] of a smooth ratio that is
    exactly 1 at both ends.  Simpson's rule therefore needs w at one point only,
    ``tau = (3 v0 + v1) / (4 (v0 + v1))``, and is exact for linear w (constant
    acceleration) and for a ratio cubic in the substituted variable.

    All arrays have shape (n,) (``h`` may be a scalar); returns the time [s], shape (n,).
    """
    total_speed = v0 + v1
    inv = 1.0 / total_speed
    tau = (0.5 * total_speed + v0) * inv
    tau *= 0.5
    dw = w1 - w0
    c1 = (2.0 * h) * a0
    c3 = (2.0 * h) * (a0 + a1) - 2.0 * dw
    c2 = dw - c1 - c3
    w_mid = c3 * tau  # Horner: w0 + tau (c1 + tau (c2 + tau c3))
    w_mid += c2
    w_mid *= tau
    w_mid += c1
    w_mid *= tau
    w_mid += w0
    np.maximum(w_mid, 1e-30, out=w_mid)  # 1e-30: representable in float32
    np.sqrt(w_mid, out=w_mid)
    total = 1.0 / w_mid
    total += inv
    total *= (2.0 / 3.0) * h
    return total


def integrate_time(
    profile: Profile,
    samples: SampleSet,
    level: ModelLevel = ModelLevel.WIND,
    gravity_mps2: float = 9.81,
    dt_s: float = DEFAULT_DT_S,
    max_time_s: float = DEFAULT_MAX_TIME_S,
    keep_history: bool = False,
) -> EnsembleRun:
    """The paper's explicit time-stepping, for all samples at once.

    Parameters
    ----------
    profile : Profile
        Sections and report chainages.
    samples : SampleSet
        n validated samples.
    level : ModelLevel
        Which terms of the force balance to keep.
    gravity_mps2 : float
        g [m/s^2].
    dt_s : float
        Time step [s], > 0.
    max_time_s : float
        A sample still rolling after this time [s] is reported as not arrived
        (stopped where it is), so a near-equilibrium cut cannot hang the loop.
    keep_history : bool
        Also return the state after every step.

    Returns
    -------
    EnsembleRun
        States at the report chainages, in float64; speeds and times interpolated
        linearly in time between the two steps around each chainage.
    """
    dt = in_range("dt_s", dt_s, "s", 0.0, 1.0, low_open=True)
    in_range("max_time_s", max_time_s, "s", 0.0, 86_400.0, low_open=True)
    coef = coefficients(profile, samples, level, gravity_mps2)
    report = profile.chainage_m
    end = profile.length_m
    n, k = samples.size, report.size
    speed_out = np.full((n, k), np.nan)
    time_out = np.full((n, k), np.nan)
    stop = np.full(n, np.nan)
    rows = np.arange(n)
    s = np.zeros(n)
    v = samples.release_speed_mps.astype(float).copy()
    t = 0.0
    moving = np.ones(n, dtype=bool)
    hist = []
    for step in range(int(np.ceil(max_time_s / dt))):
        sec = profile.section_index(s)
        a = acceleration(v, coef.a_static[rows, sec], coef.drag, coef.wind_mps)
        if keep_history:
            hist.append((np.full(n, t), s.copy(), v.copy(), a))
        v_new = np.where(moving, v + a * dt, v)
        stopped = moving & (v_new <= 0.0)
        v_new = np.where(stopped, 0.0, v_new)
        s_new = np.where(moving, s + v_new * dt, s)
        for col in range(k):
            crossed = moving & (s < report[col]) & (s_new >= report[col])
            if crossed.any():
                frac = (report[col] - s[crossed]) / (s_new[crossed] - s[crossed])
                speed_out[crossed, col] = v[crossed] + frac * (v_new[crossed] - v[crossed])
                time_out[crossed, col] = t + frac * dt
        stop = np.where(stopped, s, stop)
        moving &= ~stopped & (s_new < end)
        s, v, t = s_new, v_new, (step + 1) * dt
        if not moving.any():
            break
    timed_out = moving
    stop = np.where(timed_out, s, stop)
    history = None
    if keep_history:
        a = acceleration(
            v, coef.a_static[rows, profile.section_index(s)], coef.drag, coef.wind_mps
        )
        hist.append((np.full(n, t), s.copy(), v.copy(), a))
        times, ss, vs, accs = (np.stack(col, axis=1) for col in zip(*hist, strict=True))
        history = History(time_s=times, chainage_m=ss, speed_mps=vs, acceleration_mps2=accs)
    return EnsembleRun(
        chainage_m=report,
        speed_mps=speed_out,
        time_s=time_out,
        arrived=np.isfinite(speed_out),
        stop_chainage_m=stop,
        mass_kg=np.asarray(samples.mass_kg, dtype=float),
        history=history,
    )
