"""Per-cut identification of f_eq, many cuts solved together.

Each cut's equivalent resistance f_eq is the least-squares fit of its measured speeds over
the candidates of :data:`F_GRID_PERMILLE`, refined by a parabola through the best
candidate and its neighbours (the paper's Section 4.4 protocol; see
:mod:`hump_predictor.calibration.coasting`).  Rolling every candidate of every cut costs
397 samples a cut; here the cuts of one route are rolled as one ensemble, and the grid is
searched by bracketing: every 16th candidate first, then every 4th around the best of
those, then every candidate around the best of those (:data:`STRIDES`): 44 samples a cut
in three ensembles instead of 397.  A cut's squared error over f_eq has one minimum where
its speeds fall steadily as f_eq grows (a retarder's cap can flatten it, not split it), so
each bracket holds the best candidate of the whole grid; a best at the edge of its window
is rolled around once more.

All the cuts of one route and start are one ensemble (:data:`CUTS_PER_ENSEMBLE` at most):
the engine's cost is mostly per step, not per sample, up to a few thousand samples.  A
reading at a point of the route (a detector) is a report point of the ensemble; a reading
elsewhere (where a cut coupled, a chainage of its own) would add a grid node per cut, and
with it steps for every sample, so it is reached instead by :data:`STRETCH_PIECES` RK4
steps of its own from the last node of the shared grid before it, on that grid step's
section, vectorised over every sample (:func:`_stretch`): the grid's nodes are report
points, which adds no step.  The answer is the full search's, up to the engine's
integration error (the tolerance is tested in test/unit/test_identification.py; the speed
is measured by benchmarks/calibration_speed.py).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray
from hump_predictor.physics.dynamics import (
    acceleration,
    coefficients,
    distance_grid,
    integrate_distance,
)
from hump_predictor.physics.inputs import ModelLevel, SampleSet
from hump_predictor.physics.profile import Chainage, Profile
from hump_predictor.physics.yard import Route
from hump_predictor.service.events import Release

F_GRID_PERMILLE = np.linspace(0.1, 10.0, 397)  # candidate f_eq values of the search
STRIDES = (16, 4, 1)  # candidate spacing of each bracketing pass [grid steps]
CUTS_PER_ENSEMBLE = 512  # cuts of one route rolled together (samples: 25 per cut at most)
STRETCH_PIECES = 4  # RK4 steps from a grid node to a reading between nodes
STALL_PENALTY_MPS2 = 1e6  # squared error of a reading the cut never reaches [m^2/s^2]


@dataclass(frozen=True)
class Cut:
    """One cut to identify: its route, what was observed of it and the readings to fit.

    Attributes
    ----------
    route : Route
        The cut's route (to its destination track after any re-route).
    release : Release
        Its release: speed [m/s], mass [kg], frontal area [m^2] and drag coefficient (NaN:
        the vehicle defaults).
    wind_mps : float
        Track wind [m/s], positive = tailwind.
    chainage_m, speed_mps : tuple of float
        The readings to fit: chainage [m] and measured speed [m/s] of each, on the route.
    start_m : float
        Where the roll starts [m]: 0 = the release point.
    start_speed_mps : float
        The speed there [m/s]; NaN = the release speed.
    """

    route: Route
    release: Release
    wind_mps: float
    chainage_m: tuple[float, ...]
    speed_mps: tuple[float, ...]
    start_m: float = 0.0
    start_speed_mps: float = math.nan


def fit_cuts(cuts: Sequence[Cut], config: PredictorConfig) -> tuple[FloatArray, FloatArray]:
    """The least-squares f_eq [permille] of each cut and its RMS residual [m/s].

    NaN for a cut without a reading, or whose best candidate is an end of
    :data:`F_GRID_PERMILLE` (not identified).  Cuts of the same route and start are rolled
    together, :data:`CUTS_PER_ENSEMBLE` at a time, in order of their farthest reading.

    Parameters
    ----------
    cuts : sequence of Cut
    config : PredictorConfig
        Vehicle defaults, physics, integration step and retarder exit speeds.

    Returns
    -------
    f_permille, rms_mps : ndarray, shape (len(cuts),)
    """
    f_out = np.full(len(cuts), np.nan)
    rms_out = np.full(len(cuts), np.nan)
    groups: dict[tuple[str, float], list[int]] = {}
    for i, cut in enumerate(cuts):
        if cut.chainage_m:
            groups.setdefault((cut.route.track, cut.start_m), []).append(i)
    for members in groups.values():
        members.sort(key=lambda i: max(cuts[i].chainage_m))
        for begin in range(0, len(members), CUTS_PER_ENSEMBLE):
            batch = members[begin : begin + CUTS_PER_ENSEMBLE]
            f_out[batch], rms_out[batch] = _fit_batch([cuts[i] for i in batch], config)
    return f_out, rms_out


@dataclass(frozen=True)
class _Layout:
    """Where each reading of a batch is read off its ensemble.

    ``column``: the report column of the reading (a point of the route), or of the grid node
    it is rolled on from; ``stretch_m``: that roll's length [m] (0 for a report point);
    ``section``: the profile section of the roll; all shape (cuts, width).
    """

    profile: Profile
    column: IndexArray
    stretch_m: FloatArray
    section: IndexArray


def _layout(cuts: Sequence[Cut], used: BoolArray, config: PredictorConfig) -> _Layout:
    """The batch's profile: the route's points and every grid node up to the farthest
    reading as report points (the grid's nodes, so no step is added), and each reading's
    place on it."""
    route, start_m = cuts[0].route, cuts[0].start_m
    base = route.profile()
    points = set(base.chainage_m.tolist())
    last_m = max(c for cut in cuts for c in cut.chainage_m)
    # readings at route points, and beyond the base profile's last point, are report points
    fixed = [c for cut in cuts for c in cut.chainage_m if c in points or c > base.chainage_m[-1]]
    grid_profile, _ = with_points(base, fixed)
    nodes, _ = distance_grid(grid_profile, config.ensemble.step_m, start_m)
    nodes = nodes[(nodes > start_m) & (nodes <= last_m)]
    profile, _ = with_points(grid_profile, nodes.tolist())
    report = profile.chainage_m
    flat = np.zeros(used.shape)
    flat[used] = [c for cut in cuts for c in cut.chainage_m]
    at = np.searchsorted(report, flat, side="right") - 1  # the last report point <= reading
    exact = (at >= 0) & np.isclose(report[np.maximum(at, 0)], flat, rtol=0.0, atol=1e-9)
    from_start = used & (at < 0) | used & ~exact & (report[np.maximum(at, 0)] < start_m)
    if from_start.any():  # a reading before the first node after the start: its own node
        extra = flat[from_start].tolist()
        profile, _ = with_points(profile, extra)
        return _layout_exact(profile, flat, used)
    stretch = np.where(used & ~exact, flat - report[np.maximum(at, 0)], 0.0)
    mid = report[np.maximum(at, 0)] + 0.5 * stretch
    section = profile.section_index(mid.ravel()).reshape(used.shape)
    return _Layout(profile, np.maximum(at, 0), stretch, section)


def _layout_exact(profile: Profile, flat: FloatArray, used: BoolArray) -> _Layout:
    """Every reading a report point of ``profile``."""
    index = {c: j for j, c in enumerate(profile.chainage_m.tolist())}
    column = np.array([[index.get(float(c), 0) for c in row] for row in flat], dtype=np.intp)
    zeros = np.zeros(used.shape)
    return _Layout(profile, np.where(used, column, 0), zeros, np.zeros(used.shape, np.intp))


def _fit_batch(cuts: Sequence[Cut], config: PredictorConfig) -> tuple[FloatArray, FloatArray]:
    """:func:`fit_cuts` of cuts of one route and start, rolled as one ensemble per pass."""
    route, start_m = cuts[0].route, cuts[0].start_m
    count = np.array([len(cut.chainage_m) for cut in cuts])
    width = int(count.max())
    used = np.arange(width)[None, :] < count[:, None]  # (cuts, width): a reading, not padding
    layout = _layout(cuts, used, config)
    profile = layout.profile
    caps = caps_for(profile, route, config)
    target = np.zeros(used.shape)
    target[used] = [s for cut in cuts for s in cut.speed_mps]
    size = F_GRID_PERMILLE.size
    sse = np.full((len(cuts), size), np.inf)  # per candidate; inf = not rolled
    rows = np.arange(len(cuts))[:, None]
    low, high = np.zeros(len(cuts), dtype=int), np.full(len(cuts), size - 1)
    best = low
    for i, stride in enumerate((*STRIDES, 1, 1)):  # the last two: a best at its window's edge
        if i >= len(STRIDES) and _bracketed(sse, best).all():
            break
        steps = -(-int((high - low).max()) // stride) + 1  # to the window's top, inclusive
        candidates = np.minimum(low[:, None] + stride * np.arange(steps), high[:, None])
        at = _roll_cuts(profile, cuts, F_GRID_PERMILLE[candidates], config, caps, start_m, layout)
        error = np.where(np.isfinite(at), (at - target[:, None, :]) ** 2, STALL_PENALTY_MPS2)
        sse[rows, candidates] = np.where(used[:, None, :], error, 0.0).sum(axis=2)
        best = np.argmin(sse, axis=1)
        low, high = np.maximum(best - stride, 0), np.minimum(best + stride, size - 1)
    return _refine(sse, best, count)


def _bracketed(sse: FloatArray, best: IndexArray) -> BoolArray:
    """Whether each cut's best candidate has both neighbours rolled (or is an end of the
    grid, which is not identified anyway), shape (c,)."""
    rows, last = np.arange(sse.shape[0]), sse.shape[1] - 1
    left = (best == 0) | np.isfinite(sse[rows, np.maximum(best - 1, 0)])
    right = (best == last) | np.isfinite(sse[rows, np.minimum(best + 1, last)])
    return left & right


def _refine(sse: FloatArray, best: IndexArray, count: IndexArray) -> tuple[FloatArray, FloatArray]:
    """The parabola vertex through each best candidate and its neighbours [permille], and the
    RMS residual at the best candidate [m/s]; NaN for a best at an end of the grid."""
    size = F_GRID_PERMILLE.size
    rows = np.arange(sse.shape[0])
    inner = (best > 0) & (best < size - 1)
    y0 = sse[rows, np.clip(best - 1, 0, size - 1)]
    y1 = sse[rows, best]
    y2 = sse[rows, np.clip(best + 1, 0, size - 1)]
    curvature = y0 - 2 * y1 + y2
    step = F_GRID_PERMILLE[1] - F_GRID_PERMILLE[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        shift = np.where(curvature > 0, 0.5 * step * (y0 - y2) / curvature, 0.0)
    f_hat = np.where(inner, F_GRID_PERMILLE[best] + shift, np.nan)
    rms = np.where(inner, np.sqrt(y1 / count), np.nan)
    return f_hat, rms


def _roll_cuts(
    profile: Profile,
    cuts: Sequence[Cut],
    f_permille: FloatArray,
    config: PredictorConfig,
    caps: Mapping[int, float],
    start_m: float,
    layout: _Layout,
) -> FloatArray:
    """Speeds [m/s] at each cut's readings, shape (cuts, candidates, width): each cut rolled
    from ``start_m`` [m] with each of its row of ``f_permille`` [permille], shape (cuts,
    candidates); NaN where the sample stopped short of the reading."""
    per_cut = f_permille.shape[1]
    vehicle = config.vehicle

    def column(values: Sequence[float]) -> FloatArray:
        return np.repeat(np.asarray(values, dtype=float), per_cut)

    area = [
        vehicle.frontal_area_m2
        if math.isnan(c.release.frontal_area_m2)
        else c.release.frontal_area_m2
        for c in cuts
    ]
    cd = [
        vehicle.drag_coefficient
        if math.isnan(c.release.drag_coefficient)
        else c.release.drag_coefficient
        for c in cuts
    ]
    speed = [
        c.release.speed_mps if math.isnan(c.start_speed_mps) else c.start_speed_mps for c in cuts
    ]
    samples = SampleSet(
        release_speed_mps=column(speed),
        mass_kg=column([c.release.mass_kg for c in cuts]),
        kappa=vehicle.kappa,
        frontal_area_m2=column(area),
        drag_coefficient=column(cd),
        resistance_permille=f_permille.ravel(),
        gradient_offset_permille=0.0,
        wind_mps=column([c.wind_mps for c in cuts]),
        air_density_kgpm3=config.physics.air_density_kgpm3,
    )
    out = integrate_distance(
        profile,
        samples,
        gravity_mps2=config.physics.gravity_mps2,
        step_m=config.ensemble.step_m,
        start_chainage_m=start_m,
        speed_caps_mps=caps,
    )
    speeds = out.speed_mps.reshape(len(cuts), per_cut, -1)
    width = layout.column.shape[1]
    picks = np.broadcast_to(layout.column[:, None, :], (len(cuts), per_cut, width))
    at = np.take_along_axis(speeds, picks, axis=2).astype(np.float64)
    stretch = np.broadcast_to(layout.stretch_m[:, None, :], at.shape)
    rolled = (stretch > 0) & np.isfinite(at)
    if rolled.any():
        coeff = coefficients(profile, samples, ModelLevel.WIND, config.physics.gravity_mps2)
        sample = np.broadcast_to(
            np.arange(len(cuts) * per_cut).reshape(len(cuts), per_cut)[:, :, None], at.shape
        )[rolled]
        section = np.broadcast_to(layout.section[:, None, :], at.shape)[rolled]
        at[rolled] = _stretch(
            at[rolled],
            stretch[rolled],
            coeff.a_static[sample, section],
            coeff.drag[sample],
            coeff.wind_mps[sample],
        )
    return at


def _stretch(
    speed_mps: FloatArray,
    length_m: FloatArray,
    a_static: FloatArray,
    drag: FloatArray,
    wind_mps: FloatArray,
) -> FloatArray:
    """Speed [m/s] after ``length_m`` [m] on one section from ``speed_mps`` [m/s], in
    :data:`STRETCH_PIECES` RK4 steps of dw/ds = 2 a(sqrt(w)) in float64 (as the engine's
    accurate method); NaN where the cut stops on the way.  ``a_static`` [m/s^2], ``drag``
    [1/m], ``wind_mps`` [m/s] as in :func:`~hump_predictor.physics.dynamics.acceleration`;
    all shape (m,)."""
    h = length_m / STRETCH_PIECES
    w = speed_mps**2
    stopped = np.zeros(w.shape, dtype=bool)

    def accel(x: FloatArray) -> FloatArray:
        return np.asarray(acceleration(np.sqrt(np.maximum(x, 0.0)), a_static, drag, wind_mps))

    for _ in range(STRETCH_PIECES):
        a1 = accel(w)
        a2 = accel(w + h * a1)
        a3 = accel(w + h * a2)
        a4 = accel(w + 2.0 * h * a3)
        w = w + (h / 3.0) * (a1 + 2.0 * (a2 + a3) + a4)
        stopped |= w <= 0.0
    return np.where(stopped, np.nan, np.sqrt(np.maximum(w, 0.0)))


def with_points(profile: Profile, chainages_m: Sequence[float]) -> tuple[Profile, list[int]]:
    """``profile`` with report points at ``chainages_m`` [m] and their column indices."""
    points = {c.chainage_m: c for c in profile.chainages}
    for c in chainages_m:  # named by chainage: unique however often points are added
        points.setdefault(float(c), Chainage(f"__at_{float(c)!r}_m__", float(c)))
    ordered = tuple(points[k] for k in sorted(points))
    aug = Profile(profile.sections, ordered)
    index = {c.chainage_m: j for j, c in enumerate(ordered)}
    return aug, [index[float(c)] for c in chainages_m]


def caps_for(profile: Profile, route: Route, config: PredictorConfig) -> dict[int, float]:
    """The route's retarders among ``profile``'s report points, at their braking position's
    exit speed [m/s], by report index."""
    exits = config.decision.retarder_exit_speeds_mps
    positions = {p.name: p.position for p in route.retarders if p.position is not None}
    names = profile.chainage_names
    return {names.index(name): exits[position] for name, position in positions.items()}
