"""The Monte Carlo ensemble: sample inputs, integrate them as arrays, summarise.

Non-arrival is per sample.  Summaries follow one rule, stated once here: every
percentile is over all the samples.  A sample that never reaches a chainage counts
as 0 m/s and 0 J there (it is not moving there), so a low P5 speed is the stall
warning, and its time there never comes: the time percentile p is the time by which
p % of the ensemble has passed the chainage, NaN where fewer than p % get there.
Times therefore increase along the route and agree with ``arrival_probability``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hump_predictor.checks import InputError, in_range
from hump_predictor.physics import threads
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.dynamics import (
    DEFAULT_STEP_M,
    EnsembleRun,
    SpeedCap,
    integrate_distance,
)
from hump_predictor.physics.inputs import (
    GRADIENT_OFFSET_LIMIT_PERMILLE,
    MAX_AIR_DENSITY_KGPM3,
    MAX_DRAG_COEFFICIENT,
    MAX_FRONTAL_AREA_M2,
    MAX_KAPPA,
    MAX_MASS_KG,
    MAX_SPEED_MPS,
    MAX_WIND_MPS,
    MIN_AIR_DENSITY_KGPM3,
    MIN_MASS_KG,
    RESISTANCE_LIMIT_PERMILLE,
    ModelLevel,
    SampleSet,
)
from hump_predictor.physics.order import select_rows
from hump_predictor.physics.profile import Profile
from hump_predictor.uncertainty.distributions import (
    Distribution,
    Fixed,
    check_support,
    from_mapping,
)
from hump_predictor.uncertainty.wind_process import OrnsteinUhlenbeck, WindProcess

DEFAULT_CHUNK = 16_384  # samples integrated together; bounds memory for large ensembles
WIND_STREAM = 0x57494E44  # seed suffix of the wind process's draws ("WIND")
IMAN_CONOVER_ROUNDS = 4
THREADED_RANK_SAMPLES = 50_000  # ranks on two threads from this many samples (below: no gain)
MAX_SAMPLES = 10_000_000

# Field -> (unit, low, high) that every draw must respect.
_RANGES = {
    "release_speed_mps": ("m/s", 1e-3, MAX_SPEED_MPS),
    "mass_kg": ("kg", MIN_MASS_KG, MAX_MASS_KG),
    "kappa": ("-", 0.0, MAX_KAPPA),
    "frontal_area_m2": ("m^2", 0.0, MAX_FRONTAL_AREA_M2),
    "drag_coefficient": ("-", 0.0, MAX_DRAG_COEFFICIENT),
    "resistance_permille": ("permille", 0.0, RESISTANCE_LIMIT_PERMILLE),
    "gradient_offset_permille": (
        "permille",
        -GRADIENT_OFFSET_LIMIT_PERMILLE,
        GRADIENT_OFFSET_LIMIT_PERMILLE,
    ),
    "wind_mps": ("m/s", -MAX_WIND_MPS, MAX_WIND_MPS),
    "air_density_kgpm3": ("kg/m^3", MIN_AIR_DENSITY_KGPM3, MAX_AIR_DENSITY_KGPM3),
}

# Table 1 baseline values of the inputs a spec may leave out.
_BASELINE: dict[str, Distribution] = {
    "kappa": Fixed(0.06),
    "frontal_area_m2": Fixed(9.5),
    "drag_coefficient": Fixed(1.2),
    "resistance_permille": Fixed(2.5),
    "gradient_offset_permille": Fixed(0.0),
    "wind_mps": Fixed(0.0),
    "air_density_kgpm3": Fixed(1.225),
}


@dataclass(frozen=True)
class EnsembleSpec:
    """One distribution per input of the force balance, in the unit its name gives.

    Draw order is the field order below, each field drawing all its samples at
    once, so a seed fixes the ensemble.
    """

    release_speed_mps: Distribution
    mass_kg: Distribution
    kappa: Distribution = _BASELINE["kappa"]
    frontal_area_m2: Distribution = _BASELINE["frontal_area_m2"]
    drag_coefficient: Distribution = _BASELINE["drag_coefficient"]
    resistance_permille: Distribution = _BASELINE["resistance_permille"]
    gradient_offset_permille: Distribution = _BASELINE["gradient_offset_permille"]
    wind_mps: Distribution = _BASELINE["wind_mps"]
    air_density_kgpm3: Distribution = _BASELINE["air_density_kgpm3"]

    def __post_init__(self) -> None:
        for f in fields(self):
            unit, low, high = _RANGES[f.name]
            check_support(f.name, getattr(self, f.name), unit, low, high)

    def sample(self, rng: np.random.Generator, n: int, method: str = "random") -> SampleSet:
        """Draw ``n`` samples of every input.

        ``method`` is ``random`` (independent draws) or ``lhs``: a Latin hypercube
        (each input's n draws fall one in each of n equal-probability strata),
        paired by the Iman-Conover method so that the sample rank correlation
        between inputs is close to zero, as it is for independent inputs in the
        limit.  Percentiles and rank correlations of a given n then vary much
        less from seed to seed.

        Parameters
        ----------
        rng : numpy.random.Generator
            Source of the draws.
        n : int
            Number of samples.
        method : str
            ``random`` or ``lhs``.

        Returns
        -------
        SampleSet
            n samples, each field in its unit.
        """
        if method == "random":
            return SampleSet(
                **{f.name: getattr(self, f.name).sample(rng, n) for f in fields(self)}
            )
        if method != "lhs":
            raise InputError("sampling", method, "-", "'random' or 'lhs'")
        columns = {
            f.name: getattr(self, f.name).ppf((rng.permutation(n) + rng.random(n)) / n)
            for f in fields(self)
        }
        return SampleSet(**decorrelate(columns))

    @classmethod
    def from_mapping(cls, data: Mapping[str, object]) -> EnsembleSpec:
        """Build from YAML: ``{field: number | {kind: ..., ...}}``; absent fields keep defaults."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise InputError("distributions", unknown, "-", f"only the fields {sorted(names)}")
        for required in ("release_speed_mps", "mass_kg"):
            if required not in data:
                raise InputError("distributions", required, "-", "this field to be given")
        return cls(**{k: from_mapping(k, v) for k, v in data.items()})


@dataclass(frozen=True)
class EnsembleSummary:
    """Percentile envelopes and sensitivities at the report chainages.

    Attributes
    ----------
    chainage_name : tuple of str
        Names of the k report chainages.
    chainage_m : ndarray, shape (k,)
        Their positions [m from the release point].
    percentiles : tuple of float
        The percentiles reported [%], p of them.
    speed_mps, time_s, energy_j : ndarray, shape (p, k)
        Percentiles of speed [m/s], time after release [s] and translational
        kinetic energy [J] (see the module docstring for non-arrivals).
    arrival_probability : ndarray, shape (k,)
        Share of samples that reach each chainage [-].
    stop_chainage_m : ndarray, shape (n_stopped,)
        Where the samples that stopped came to rest [m].
    spearman : dict
        ``spearman[output][input]``: rank correlation [-], shape (k,), of each
        varying input with ``speed``, ``time`` and ``energy``.
    samples : int
        Ensemble size n.
    seed : int or tuple of int
        The entropy the samples were drawn with, as given.
    """

    chainage_name: tuple[str, ...]
    chainage_m: FloatArray
    percentiles: tuple[float, ...]
    speed_mps: FloatArray
    time_s: FloatArray
    energy_j: FloatArray
    arrival_probability: FloatArray
    stop_chainage_m: FloatArray
    spearman: dict[str, dict[str, FloatArray]]
    samples: int
    seed: int | tuple[int, ...]


def simulate(
    profile: Profile,
    spec: EnsembleSpec,
    samples: int,
    seed: int | Sequence[int],
    level: ModelLevel = ModelLevel.WIND,
    step_m: float = DEFAULT_STEP_M,
    chunk: int = DEFAULT_CHUNK,
    speed_caps_mps: (
        Mapping[int, SpeedCap] | Callable[[SampleSet], Mapping[int, SpeedCap]] | None
    ) = None,
    sampling: str = "random",
    gravity_mps2: float = 9.81,
    wind_process: WindProcess | None = None,
) -> tuple[SampleSet, EnsembleRun]:
    """Sample ``spec`` and integrate every sample over ``profile``, ``chunk`` at a time.

    Parameters
    ----------
    profile : Profile
    spec : EnsembleSpec
    samples : int
        Ensemble size n, >= 2.
    seed : int or sequence of int
        Entropy of ``numpy.random.default_rng``; the same seed gives the same draws.
    level : ModelLevel
    step_m : float
        Largest distance step of the integrator [m].
    chunk : int
        Samples integrated at once; memory grows with it, not with ``samples``.
    speed_caps_mps : mapping, or callable returning one, optional
        Retarder exit speeds or rules by report chainage index [m/s]; see
        :func:`~hump_predictor.physics.dynamics.integrate_distance`.  A callable is given
        the drawn samples and returns the mapping (the advice, which depends on them);
        then the samples are integrated in one chunk, so that a rule sees them all.
    sampling : str
        ``random`` or ``lhs``; see :meth:`EnsembleSpec.sample`.
    gravity_mps2 : float
        Gravitational acceleration g [m/s^2].
    wind_process : WindProcess, optional
        The wind's fluctuation during the roll around each sample's drawn wind; its draws
        come from a stream of their own (``seed`` + WIND_STREAM), so the inputs are those
        of the constant-wind ensemble.  None, or sigma 0: each sample's wind is constant.

    Returns
    -------
    inputs : SampleSet
        The n drawn samples.
    run : EnsembleRun
        Their states at every report chainage.
    """
    n = int(in_range("samples", samples, "-", 2, MAX_SAMPLES))
    size = int(in_range("chunk", chunk, "-", 1, MAX_SAMPLES))
    entropy = [seed] if isinstance(seed, int) else list(seed)
    for i, part in enumerate(entropy):
        if isinstance(part, bool) or not isinstance(part, int | np.integer) or part < 0:
            raise InputError(f"seed[{i}]", part, "-", "a non-negative integer")
    rng = np.random.default_rng(entropy)
    inputs = spec.sample(rng, n, sampling)
    if callable(speed_caps_mps):
        speed_caps_mps, size = speed_caps_mps(inputs), n
    varying = wind_process is not None and not wind_process.constant
    wind_rng = np.random.default_rng([*entropy, WIND_STREAM]) if varying else None

    def path(part: SampleSet) -> OrnsteinUhlenbeck | None:
        if wind_process is None or wind_rng is None:
            return None
        return wind_process.path(np.asarray(part.wind_mps, dtype=float), wind_rng)

    if n <= size:  # one chunk: no slicing, no copies
        return inputs, integrate_distance(
            profile,
            inputs,
            level,
            gravity_mps2=gravity_mps2,
            step_m=step_m,
            speed_caps_mps=speed_caps_mps,
            wind_path=path(inputs),
        )
    parts = [inputs.take(slice(i, i + size)) for i in range(0, n, size)]
    runs = [
        integrate_distance(
            profile,
            part,
            level,
            gravity_mps2=gravity_mps2,
            step_m=step_m,
            speed_caps_mps=speed_caps_mps,
            wind_path=path(part),
        )
        for part in parts
    ]
    winds = [r.wind_mps for r in runs if r.wind_mps is not None]
    run = EnsembleRun(
        chainage_m=profile.chainage_m,
        speed_mps=np.concatenate([r.speed_mps for r in runs]),
        time_s=np.concatenate([r.time_s for r in runs]),
        arrived=np.concatenate([r.arrived for r in runs]),
        stop_chainage_m=np.concatenate([r.stop_chainage_m for r in runs]),
        mass_kg=np.asarray(inputs.mass_kg, dtype=float),
        wind_mps=np.concatenate(winds) if winds else None,
    )
    return inputs, run


def decorrelate(columns: dict[str, FloatArray]) -> dict[str, FloatArray]:
    """Reorder the varying columns so their sample rank correlations are near zero.

    After Iman and Conover (1982), with rank scores so that it is the rank
    (Spearman) correlation that is removed: the ranks are whitened by the inverse
    Cholesky factor of their correlation, and each column is rearranged to the
    ranks of its whitened scores; a few rounds remove what the integer ranks
    leave.  The values of each column (its marginal sample) are unchanged.

    Parameters
    ----------
    columns : dict of str to ndarray, shape (n,)
        One column per input, each in its field's unit.

    Returns
    -------
    dict of str to ndarray, shape (n,)
        The same keys and units, the varying columns reordered.
    """
    varying = [k for k, v in columns.items() if np.ptp(v) > 0]
    if len(varying) < 2:
        return columns
    n = columns[varying[0]].size
    out = dict(columns)
    for _ in range(IMAN_CONOVER_ROUNDS):  # each round removes most of what is left
        scores = ranks(np.column_stack([out[k] for k in varying])) - (n + 1) / 2
        lower = np.linalg.cholesky(np.corrcoef(scores, rowvar=False))
        white = np.linalg.solve(lower, scores.T).T
        for j, key in enumerate(varying):
            out[key] = np.sort(out[key])[np.argsort(np.argsort(white[:, j]))]
    return out


def run_ensemble(
    profile: Profile,
    spec: EnsembleSpec,
    samples: int,
    seed: int,
    percentiles: Sequence[float] = (5.0, 50.0, 95.0),
    level: ModelLevel = ModelLevel.WIND,
    step_m: float = DEFAULT_STEP_M,
    chunk: int = DEFAULT_CHUNK,
    with_spearman: bool = True,
    sampling: str = "random",
) -> EnsembleSummary:
    """Sample, integrate and summarise: :func:`simulate` then :func:`summarise`.

    ``percentiles`` are in [%]; ``with_spearman`` adds the rank correlations
    (a sort per column).  Other parameters as in :func:`simulate`.
    """
    pct = tuple(
        in_range(f"percentiles[{i}]", p, "%", 0.0, 100.0) for i, p in enumerate(percentiles)
    )
    inputs, run = simulate(profile, spec, samples, seed, level, step_m, chunk, sampling=sampling)
    return summarise(profile, run, inputs if with_spearman else None, pct, seed)


def summarise(
    profile: Profile,
    run: EnsembleRun,
    inputs: SampleSet | None,
    percentiles_pct: Sequence[float],
    seed: int | Sequence[int],
) -> EnsembleSummary:
    """Percentiles, arrival probability and (if ``inputs``) rank correlations of a run.

    Every percentile is taken over all n samples.  A sample that stops short counts with
    speed 0 and energy 0 at the chainages it does not reach, and with a time that never
    comes: the time percentile p at a chainage is the time by which p % of the ensemble
    has passed it, NaN where fewer than p % of the samples get there.  So times increase
    along the route sample by sample and percentile by percentile, and they agree with
    the arrival probability.
    """
    k = run.chainage_m.size
    spearman = {}
    if inputs is None:
        table = _selected_percentiles(_output_rows(run), percentiles_pct)
    else:
        speed = np.where(run.arrived, run.speed_mps, 0.0)
        energy = np.where(run.arrived, run.energy_j, 0.0)
        # A sample that stops short never passes the later chainages: its time there is +inf.
        time = np.where(run.arrived, run.time_s, np.inf)
        outputs = np.hstack((speed, energy, time))
        # One sort of every input and output column serves the ranks and the percentiles.
        table_all, ordered = _ranked(inputs, outputs)
        table = sorted_percentiles(ordered, percentiles_pct)
        spearman = {
            name: {key: rho[i * k : (i + 1) * k] for key, rho in table_all.items()}
            for i, name in enumerate(("speed", "energy", "time"))
        }
    stops = run.stop_chainage_m
    return EnsembleSummary(
        chainage_name=profile.chainage_names,
        chainage_m=run.chainage_m,
        percentiles=tuple(float(p) for p in percentiles_pct),
        speed_mps=table[:, :k],
        time_s=np.where(np.isinf(table[:, 2 * k :]), np.nan, table[:, 2 * k :]),
        energy_j=table[:, k : 2 * k],
        arrival_probability=run.arrived.mean(axis=0),
        stop_chainage_m=stops[np.isfinite(stops)],
        spearman=spearman,
        samples=int(run.speed_mps.shape[0]),
        seed=seed if isinstance(seed, int) else tuple(seed),
    )


def _output_rows(run: EnsembleRun) -> NDArray[np.float32]:
    """Speed [m/s], energy [J] and time [s] of ``run`` at its k chainages as the float32 rows
    :func:`percentiles` sorts, shape (3 k, n): 0 m/s, 0 J and +inf s where a sample did not
    arrive (a time that never comes).  Cast straight into the rows, with no (n, 3 k) copies
    in between: the same values as ``percentiles`` of the columns side by side."""
    k, n = run.chainage_m.size, run.speed_mps.shape[0]
    rows = np.empty((3 * k, n), dtype=np.float32)
    missing = ~run.arrived.T
    for i, (values, absent) in enumerate(
        ((run.speed_mps, 0.0), (run.energy_j, 0.0), (run.time_s, np.inf))
    ):
        part = rows[i * k : (i + 1) * k]
        np.copyto(part, values.T, casting="same_kind")
        np.copyto(part, np.float32(absent), where=missing)
    return rows


def percentiles(values: FloatArray, percentiles_pct: Sequence[float]) -> FloatArray:
    """Linear-interpolation percentiles of each column over its entries that are not NaN.

    ``numpy.nanpercentile(values, q, axis=0)`` (method "linear"), computed on the float32
    columns laid out as rows, with the entries it interpolates between selected
    (:mod:`~hump_predictor.physics.order`: exactly the entries a sort puts there, without
    the sort); float32 halves the work, and its rounding (6e-8 relative) is far below any
    spread it summarises.  ``+inf`` is an entry larger than every number (a time that
    never comes): a percentile that falls on it, or between a number and it, is ``+inf``.

    Parameters
    ----------
    values : ndarray, shape (n, k)
        NaN marks a missing entry; +inf an entry beyond every number.
    percentiles_pct : sequence of float
        Percentiles [%], each in [0, 100].

    Returns
    -------
    ndarray, shape (len(percentiles_pct), k)
        NaN for a column without entries.
    """
    return _selected_percentiles(np.ascontiguousarray(values.T, dtype=np.float32), percentiles_pct)


def _selected_percentiles(
    rows: NDArray[np.floating[Any]], percentiles_pct: Sequence[float]
) -> FloatArray:
    """:func:`percentiles` of columns laid out as rows, shape (k, n): the two entries each
    percentile falls between, selected (:func:`~hump_predictor.physics.order.select_rows`),
    then interpolated."""
    count = rows.shape[1] - np.isnan(rows).sum(axis=1)
    position, low, high = _positions(percentiles_pct, count)
    wanted = np.concatenate((low, high)).T  # (k, 2 p): each row's positions, any order
    order = np.argsort(wanted, axis=1, kind="stable")
    found = select_rows(rows, np.take_along_axis(wanted, order, axis=1))
    values = np.empty_like(found)
    np.put_along_axis(values, order, found, axis=1)
    p = low.shape[0]
    return _interpolated(values[:, :p].T, values[:, p:].T, position, low, count)


def _positions(
    percentiles_pct: Sequence[float], count: NDArray[np.intp]
) -> tuple[FloatArray, NDArray[np.intp], NDArray[np.intp]]:
    """Where each percentile falls among each row's ``count`` ordered entries: its position
    [-] and the entries below and above it, each shape (len(percentiles_pct), k)."""
    q = np.asarray(percentiles_pct, dtype=float) / 100.0
    position = q[:, None] * np.maximum(count - 1, 0)[None, :]
    low = np.floor(position).astype(int)
    high = np.minimum(low + 1, np.maximum(count - 1, 0))
    return position, low, high


def sorted_percentiles(
    rows: NDArray[np.floating[Any]], percentiles_pct: Sequence[float]
) -> FloatArray:
    """:func:`percentiles` of columns already sorted, laid out as rows.

    Parameters
    ----------
    rows : ndarray, shape (k, n)
        Each row one column's entries in ascending order, +inf after every number, NaN last.
    percentiles_pct : sequence of float
        Percentiles [%], each in [0, 100].

    Returns
    -------
    ndarray, shape (len(percentiles_pct), k)
    """
    count = rows.shape[1] - np.isnan(rows).sum(axis=1)
    position, low, high = _positions(percentiles_pct, count)
    at_low = np.take_along_axis(rows, low.T, axis=1).T
    at_high = np.take_along_axis(rows, high.T, axis=1).T
    return _interpolated(at_low, at_high, position, low, count)


def _interpolated(
    at_low: NDArray[np.floating[Any]],
    at_high: NDArray[np.floating[Any]],
    position: FloatArray,
    low: NDArray[np.intp],
    count: NDArray[np.intp],
) -> FloatArray:
    """The percentiles between the entries ``at_low`` and ``at_high`` at ``position``
    (each (p, k)), NaN for a row without entries (``count`` 0); +inf on or beyond +inf."""
    below, above = at_low.astype(float), at_high.astype(float)
    fraction = position - low
    with np.errstate(invalid="ignore"):  # inf - inf and 0 * inf, resolved just below
        out = below + fraction * (above - below)
    out = np.where(np.isposinf(above) & (fraction == 0), below, out)
    out[np.isposinf(below)] = np.inf
    out[:, count == 0] = np.nan
    return out


def rank_correlations(inputs: SampleSet, output: FloatArray) -> dict[str, FloatArray]:
    """Spearman correlation of every varying input with each column of ``output``.

    ``scipy.stats.spearmanr`` of each pair, ties averaged (stalled samples all at 0 m/s
    share one rank), computed on one ranking pass over the inputs and the output columns
    together (:func:`ranks`) and one matrix product of the centred ranks.

    Parameters
    ----------
    inputs : SampleSet
        n samples.
    output : ndarray, shape (n, k)
        One output per sample and column, in any unit (only ranks count).

    Returns
    -------
    dict of str to ndarray, shape (k,)
        Input name -> rank correlations [-]; inputs that do not vary are left out.
        A constant output column, or one with a NaN, gives NaN.
    """
    return _ranked(inputs, output)[0]


def _ranked(inputs: SampleSet, output: FloatArray) -> tuple[dict[str, FloatArray], FloatArray]:
    """:func:`rank_correlations`, and the output columns sorted by the same pass, as rows
    (shape (k, n), NaN last)."""
    names = [f.name for f in fields(inputs) if np.ptp(getattr(inputs, f.name)) > 0]
    n = output.shape[0]
    columns = [np.broadcast_to(getattr(inputs, name), (n,)) for name in names]
    # Stacked as rows and passed transposed, so ranks() sorts them without another copy.
    ordered = np.empty((len(names) + output.shape[1], n))
    centred = ranks(np.vstack([*columns, output.T]).T, ordered) - (n + 1) / 2  # the mean rank
    norm = np.sqrt(np.einsum("ij,ij->j", centred, centred))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = (centred[:, : len(names)].T @ centred[:, len(names) :]) / np.outer(
            norm[: len(names)], norm[len(names) :]
        )
    return {name: rho[i] for i, name in enumerate(names)}, ordered[len(names) :]


def ranks(values: FloatArray, ordered: FloatArray | None = None) -> FloatArray:
    """Ranks of each column, ties averaged: ``scipy.stats.rankdata(values, axis=0)``.

    Each column is laid out as a row (so its sort runs on contiguous memory) and ranked on
    its own: a column without ties takes its ranks straight from its order, one with ties
    gives each run of equal values the mean of its ranks.  Columns of at least
    :data:`THREADED_RANK_SAMPLES` values are ranked on two threads
    (:func:`~hump_predictor.physics.threads.split`: numpy's sort releases the GIL;
    benchmarks/mc_speed.py measures the gain); each column's ranks do not depend on which
    thread ranks it.

    Parameters
    ----------
    values : ndarray, shape (n, m)
        Any unit; +inf ranks above every number.
    ordered : ndarray, shape (m, n), optional
        Filled with each column in ascending order (NaN last), as a row.

    Returns
    -------
    ndarray, shape (n, m)
        Ranks 1..n [-]; a column holding a NaN is NaN throughout (as scipy).
    """
    rows = np.ascontiguousarray(np.asarray(values, dtype=float).T)
    n = rows.shape[1]
    out = np.empty_like(rows)
    steps = np.arange(1.0, n + 1.0)

    def rank(i: int) -> None:
        row, dest = rows[i], out[i]
        index = row.argsort()
        values_sorted = row[index]
        if ordered is not None:
            ordered[i] = values_sorted
        if n and np.isnan(values_sorted[-1]):  # NaN sorts last
            dest[:] = np.nan
            return
        new = np.empty(n, dtype=bool)  # whether each sorted entry starts a run of equal values
        new[:1] = True
        np.not_equal(values_sorted[1:], values_sorted[:-1], out=new[1:])
        if new.all():
            dest[index] = steps
        else:
            starts = np.flatnonzero(new)
            ends = np.append(starts[1:], n)
            dest[index] = np.repeat((starts + 1 + ends) / 2, ends - starts)

    def rank_rows(lo: int, hi: int) -> None:
        for i in range(lo, hi):
            rank(i)

    if n >= THREADED_RANK_SAMPLES:  # two threads (measured: below this, no gain)
        threads.split(rank_rows, rows.shape[0], rows.size)
    else:
        rank_rows(0, rows.shape[0])
    return out.T
