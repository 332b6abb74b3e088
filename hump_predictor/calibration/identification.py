"""Per-cut identification of f_eq, many cuts solved together.

Each cut's equivalent resistance f_eq is the least-squares fit of its measured speeds over
the candidates of :data:`F_GRID_PERMILLE`, refined by a parabola through the best
candidate and its neighbours (the paper's Section 4.4 protocol; see
:mod:`hump_predictor.calibration.coasting`).  Rolling every candidate of every cut costs
397 samples a cut; here the cuts of one route are rolled as one ensemble, in two passes:

1. the estimate: the :data:`COARSE_CANDIDATES` (20) of every cut, on a grid
   :data:`COARSE_STEP_FACTOR` times coarser; each reading's w = v^2 is nearly linear in
   f_eq, so a parabola through the best of them and its neighbours places the best
   candidate of the grid to within a candidate or two (:func:`_first_window`);
2. the search: :data:`WINDOW` candidates each side of that, on the engine's grid; a cut
   whose best is not bracketed by candidates rolled (or that could reach more readings at
   a smaller f_eq) rolls a wider window, only its own candidates not yet rolled
   (:func:`_search`): a few cuts in a hundred, in a third, small ensemble.

About 25 samples a cut in two ensembles instead of 397.  A cut's squared error over f_eq
has one minimum where its speeds fall steadily as f_eq grows (a retarder's cap can flatten
it, not split it) among the candidates that reach as many readings as the smallest f_eq;
a reading a candidate does not reach adds :data:`STALL_PENALTY_MPS2`, so where the cut
nearly stops at a reading its best can be the last candidate that reaches it: the window
then covers the coarse interval before that stop.

All the cuts of one route and start are one ensemble (:data:`CUTS_PER_ENSEMBLE` at most):
the engine's cost is mostly per step, not per sample, up to a few thousand samples.  A
reading at a point of the route (a detector), and the batch's farthest reading, are report
points of the ensemble; any other reading (where a cut coupled, a chainage of its own)
would add a grid node per cut, and with it steps for every sample, so it is reached instead
by :data:`STRETCH_PIECES` RK4 steps of its own from the last node of the shared grid before
it (from a retarder's exit, where that node is a retarder), on that grid step's section,
vectorised over every sample (:func:`_stretch`): the grid's nodes are report points, which
adds no step.  A sample past its cut's last reading is stopped at the next node
(:func:`_stops`), not rolled on to the farthest.  The answer is the full search's, up to
the engine's integration error (the tolerance is tested in
test/unit/test_identification.py; the speed is measured by
benchmarks/calibration_speed.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray
from hump_predictor.physics.dynamics import (
    SpeedCap,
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
# Candidates of the estimate (indices into F_GRID_PERMILLE): every 16th up to 6.1 permille,
# where the f_eq of nearly every cut lies, every 48th above, and the last.
COARSE_CANDIDATES = np.unique(np.r_[np.arange(0, 241, 16), np.arange(240, 397, 48), 396])
COARSE_STEP_FACTOR = 4.0  # the estimate's integration step [ensemble.step_m]
MAX_COARSE_STEP_M = 100.0  # ... at most [m] (distance_grid's limit)
WINDOW = 2  # candidates each side of the estimate in the first search pass [grid steps]
CUTS_PER_ENSEMBLE = 512  # cuts of one route rolled together (samples: 20 per cut at most)
NO_EXIT_MPS = 1e3  # the exit speed of a node without a retarder [m/s]: none is that fast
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
class _Batch:
    """Cuts of one route and start, their readings and inputs as arrays.

    ``used``: a reading, not padding; ``chainage_m`` [m] and ``target_mps`` [m/s]: the
    readings; all shape (c, width).  ``count``: readings per cut; ``speed_mps`` [m/s] (at
    the start), ``mass_kg`` [kg], ``area_m2`` [m^2], ``cd`` [-] and ``wind_mps`` [m/s]:
    shape (c,).
    """

    cuts: Sequence[Cut]
    config: PredictorConfig
    count: IndexArray
    used: BoolArray
    chainage_m: FloatArray
    target_mps: FloatArray
    speed_mps: FloatArray
    mass_kg: FloatArray
    area_m2: FloatArray
    cd: FloatArray
    wind_mps: FloatArray

    @classmethod
    def of(cls, cuts: Sequence[Cut], config: PredictorConfig) -> _Batch:
        """The batch of ``cuts`` (each with a reading), vehicle defaults from ``config``."""
        count = np.array([len(cut.chainage_m) for cut in cuts], dtype=np.intp)
        used = np.arange(int(count.max()))[None, :] < count[:, None]
        chainage, target = np.zeros(used.shape), np.zeros(used.shape)
        chainage[used] = [c for cut in cuts for c in cut.chainage_m]
        target[used] = [s for cut in cuts for s in cut.speed_mps]
        vehicle = config.vehicle
        releases = [cut.release for cut in cuts]
        return cls(
            cuts,
            config,
            count,
            used,
            chainage,
            target,
            speed_mps=np.array(
                [
                    c.release.speed_mps if math.isnan(c.start_speed_mps) else c.start_speed_mps
                    for c in cuts
                ]
            ),
            mass_kg=np.array([r.mass_kg for r in releases]),
            area_m2=np.array(
                [
                    vehicle.frontal_area_m2 if math.isnan(r.frontal_area_m2) else r.frontal_area_m2
                    for r in releases
                ]
            ),
            cd=np.array(
                [
                    vehicle.drag_coefficient
                    if math.isnan(r.drag_coefficient)
                    else r.drag_coefficient
                    for r in releases
                ]
            ),
            wind_mps=np.array([cut.wind_mps for cut in cuts]),
        )

    def roll(self, owner: IndexArray, f_permille: FloatArray, layout: _Layout) -> FloatArray:
        """Speeds [m/s] at the readings of cut ``owner`` of each sample, rolled with its
        ``f_permille`` [permille] on ``layout``; both shape (s,); returns shape (s, width),
        NaN where the sample stopped short of the reading (or padding)."""
        config = self.config
        samples = SampleSet(
            release_speed_mps=self.speed_mps[owner],
            mass_kg=self.mass_kg[owner],
            kappa=config.vehicle.kappa,
            frontal_area_m2=self.area_m2[owner],
            drag_coefficient=self.cd[owner],
            resistance_permille=f_permille,
            gradient_offset_permille=0.0,
            wind_mps=self.wind_mps[owner],
            air_density_kgpm3=config.physics.air_density_kgpm3,
        )
        profile, first = layout.profile, self.cuts[0]
        out = integrate_distance(
            profile,
            samples,
            gravity_mps2=config.physics.gravity_mps2,
            step_m=layout.step_m,
            start_chainage_m=first.start_m,
            speed_caps_mps=_stops(layout, self.chainage_m.max(axis=1)[owner]),
        )
        at = np.take_along_axis(out.speed_mps, layout.column[owner], axis=1).astype(np.float64)
        stretch = layout.stretch_m[owner]
        rolled = (stretch > 0) & np.isfinite(at)
        if rolled.any():
            coeff = coefficients(profile, samples, ModelLevel.WIND, config.physics.gravity_mps2)
            sample = np.broadcast_to(np.arange(owner.size)[:, None], at.shape)[rolled]
            at[rolled] = _stretch(
                np.minimum(at[rolled], layout.exit_mps[owner][rolled]),
                stretch[rolled],
                coeff.a_static[sample, layout.section[owner][rolled]],
                coeff.drag[sample],
                coeff.wind_mps[sample],
            )
        return at

    def error(self, owner: IndexArray, at: FloatArray) -> tuple[FloatArray, IndexArray]:
        """The squared error [m^2/s^2] of speeds ``at`` [m/s], shape (s, width), at the
        readings of cut ``owner``, shape (s,) (a reading not reached costs
        :data:`STALL_PENALTY_MPS2`), and the number of those readings; both shape (s,)."""
        used = self.used[owner]
        reached = np.isfinite(at)
        error = np.where(reached, (at - self.target_mps[owner]) ** 2, STALL_PENALTY_MPS2)
        stalls = (used & ~reached).sum(axis=1)
        return np.where(used, error, 0.0).sum(axis=1), stalls


@dataclass(frozen=True)
class _Layout:
    """Where each reading of a batch is read off its ensemble, on a grid of ``step_m`` [m].

    ``caps``: the retarders' exit speeds [m/s] by report index (:func:`caps_for`);
    ``column``: the report column of the reading (a point of the route), or of the grid node
    it is rolled on from; ``stretch_m``: that roll's length [m] (0 for a report point);
    ``section``: the profile section of the roll; ``exit_mps``: the exit speed [m/s] of a
    retarder at that node (inf: none), where the roll starts; all shape (cuts, width).
    """

    profile: Profile
    step_m: float
    caps: dict[int, float]
    column: IndexArray
    stretch_m: FloatArray
    section: IndexArray
    exit_mps: FloatArray


def _stops(layout: _Layout, last_m: FloatArray) -> dict[int, SpeedCap]:
    """``layout``'s retarders, and an exit speed of 0 for each sample at the first report
    point at or beyond its last reading (``last_m`` [m], shape (s,)): a sample past its
    readings stops there instead of rolling on (perhaps crawling, in the steps the engine
    refines) to the batch's farthest reading."""
    report = layout.profile.chainage_m
    end = np.searchsorted(report, last_m - 1e-9, side="left")
    caps: dict[int, SpeedCap] = dict(layout.caps)
    for j in np.unique(end[end < report.size - 1]).tolist():
        caps[j] = _stop(end == j, layout.caps.get(j, NO_EXIT_MPS))
    return caps


def _stop(mask: BoolArray, exit_mps: float) -> SpeedCap:
    """A retarder's rule: exit speed 0 [m/s] for the samples of ``mask``, shape (s,), and
    ``exit_mps`` [m/s] for the others."""

    def rule(entry_mps: FloatArray, time_s: FloatArray) -> FloatArray:
        return np.where(mask, 0.0, exit_mps)

    return rule


def _layout(batch: _Batch, step_m: float) -> _Layout:
    """The batch's profile on a grid of ``step_m`` [m]: the route's points, the farthest
    reading and every grid node up to it as report points (the grid's nodes, so no step is
    added), and each reading's place on it."""
    route, start_m = batch.cuts[0].route, batch.cuts[0].start_m
    used, flat = batch.used, batch.chainage_m
    base = route.profile()
    # readings at route points, and the farthest, are report points; every other reading
    # is rolled on from the grid node before it (a node of its own would add a step)
    fixed = np.intersect1d(flat[used], base.chainage_m).tolist()
    grid_profile, _ = with_points(base, [*fixed, float(flat[used].max())])
    nodes, _ = distance_grid(grid_profile, step_m, start_m)
    profile, _ = with_points(grid_profile, nodes[nodes > start_m].tolist())
    report = profile.chainage_m
    at = np.searchsorted(report, flat, side="right") - 1  # the last report point <= reading
    exact = (at >= 0) & np.isclose(report[np.maximum(at, 0)], flat, rtol=0.0, atol=1e-9)
    from_start = used & (at < 0) | used & ~exact & (report[np.maximum(at, 0)] < start_m)
    if from_start.any():  # a reading before the first node after the start: its own node
        profile, _ = with_points(profile, flat[from_start].tolist())
        index = {c: j for j, c in enumerate(profile.chainage_m.tolist())}
        column = np.array([[index.get(float(c), 0) for c in row] for row in flat], np.intp)
        zeros = np.zeros(used.shape)
        return _Layout(
            profile,
            step_m,
            caps_for(profile, route, batch.config),
            np.where(used, column, 0),
            zeros,
            np.zeros(used.shape, np.intp),
            np.full(used.shape, np.inf),
        )
    column = np.maximum(at, 0)
    stretch = np.where(used & ~exact, flat - report[column], 0.0)
    section = profile.section_index((report[column] + 0.5 * stretch).ravel()).reshape(used.shape)
    caps = caps_for(profile, route, batch.config)
    exits = np.full(report.size, np.inf)
    exits[list(caps)] = list(caps.values())
    return _Layout(profile, step_m, caps, column, stretch, section, exits[column])


def _fit_batch(cuts: Sequence[Cut], config: PredictorConfig) -> tuple[FloatArray, FloatArray]:
    """:func:`fit_cuts` of cuts of one route and start: the estimate, then the search."""
    batch = _Batch.of(cuts, config)
    n, step_m = len(cuts), config.ensemble.step_m
    coarse = COARSE_CANDIDATES
    owner = np.repeat(np.arange(n), coarse.size)
    layout = _layout(batch, min(COARSE_STEP_FACTOR * step_m, MAX_COARSE_STEP_M))
    at = batch.roll(owner, np.tile(F_GRID_PERMILLE[coarse], n), layout)
    sse, stalls = batch.error(owner, at)
    shape = (n, coarse.size)
    low, high = _first_window(
        at.reshape(*shape, -1), sse.reshape(shape), stalls.reshape(shape), batch, coarse
    )
    return _search(batch, _layout(batch, step_m), low, high, coarse, stalls.reshape(shape))


def _first_window(
    at: FloatArray, sse: FloatArray, stalls: IndexArray, batch: _Batch, coarse: IndexArray
) -> tuple[IndexArray, IndexArray]:
    """The first candidates to roll of each cut (grid indices ``low`` to ``high``, shape
    (c,)), from its speeds ``at`` [m/s], squared error [m^2/s^2] and stalls at the
    ``coarse`` candidates, shape (c, k, width) and (c, k).

    w = v^2 is interpolated in f_eq by a parabola through the best coarse candidate and its
    neighbours, and the squared error of that fit taken at every candidate between them: the
    window is :data:`WINDOW` candidates each side of the best of those.  Where it reaches
    the coarse interval before a stall (the cut stops short of a reading, its squared error
    jumps), the window covers that interval: the best may lie at its edge."""
    n, k = sse.shape
    rows, size = np.arange(n), F_GRID_PERMILLE.size
    best = np.argmin(sse, axis=1)
    # the parabola's points: clear of a next candidate that stops short of a reading (its
    # w there is unknown); it is taken from the candidate before the best to the one after
    stop_next = stalls[rows, np.minimum(best + 1, k - 1)] > stalls[rows, best]
    center = np.where(stop_next & (best >= 2), best - 1, np.clip(best, 1, k - 2))
    around = center[:, None] + np.arange(-1, 2)  # (c, 3)
    x = coarse[around].astype(float)
    w = at[rows[:, None], around] ** 2  # (c, 3, width)
    first, end = coarse[np.maximum(best - 1, 0)], coarse[np.minimum(best + 1, k - 1)]
    grid = np.minimum(first[:, None] + np.arange(int((end - first).max()) + 1), end[:, None])
    w_fit = np.zeros((n, grid.shape[1], w.shape[2]))
    for i in range(3):  # Lagrange's form of the parabola
        a, b = (j for j in range(3) if j != i)
        weight = (grid - x[:, a, None]) * (grid - x[:, b, None])
        weight /= ((x[:, i] - x[:, a]) * (x[:, i] - x[:, b]))[:, None]
        w_fit += weight[:, :, None] * w[:, i, None, :]
    with np.errstate(invalid="ignore"):
        v_fit = np.where(w_fit > 0.0, np.sqrt(np.abs(w_fit)), np.nan)
    owner = np.repeat(rows, grid.shape[1])
    fit_sse, _ = batch.error(owner, v_fit.reshape(owner.size, -1))
    guess = grid[rows, np.argmin(fit_sse.reshape(grid.shape), axis=1)].astype(np.intp)
    low, high = np.maximum(guess - WINDOW, 0), np.minimum(guess + WINDOW, size - 1)
    # the first coarse candidate above the best with more stalls, and the one before it
    more = (stalls > stalls[rows, best][:, None]) & (np.arange(k) > best[:, None])
    cliff = np.where(more.any(axis=1), np.argmax(more, axis=1), 0)
    near = more.any(axis=1) & (high >= coarse[np.maximum(cliff - 1, 0)])
    low = np.where(near, np.minimum(low, coarse[np.maximum(cliff - 1, 0)]), low)
    high = np.where(near, np.maximum(high, coarse[cliff]), high)
    return low, high


def _search(
    batch: _Batch,
    layout: _Layout,
    low: IndexArray,
    high: IndexArray,
    coarse: IndexArray,
    coarse_stalls: IndexArray,
) -> tuple[FloatArray, FloatArray]:
    """The full search's answer from windows of candidates, rolled on ``layout``.

    Each cut's candidates ``low`` to ``high`` (grid indices, shape (c,)) are rolled; a cut
    whose best is not yet the best of the grid (:func:`_settled`) then rolls a window twice
    as wide around it, or, where its best stops short of a reading, down from it to the last
    of the ``coarse`` candidates with fewer stalls (``coarse_stalls``, shape (c, k)); and
    so on.  Only candidates not yet rolled are rolled."""
    n, size = low.size, F_GRID_PERMILLE.size
    sse = np.full((n, size), np.inf)  # per candidate; inf = not rolled
    stalls = np.full((n, size), -1, dtype=np.intp)  # readings not reached; -1 = not rolled
    todo, half = np.arange(n), WINDOW
    while todo.size:
        window = low[:, None] + np.arange(int((high - low).max()) + 1)
        clipped = np.minimum(window, size - 1)
        new = (window <= high[:, None]) & np.isinf(sse[todo[:, None], clipped])
        owner, index = np.broadcast_to(todo[:, None], window.shape)[new], window[new]
        sse[owner, index], stalls[owner, index] = batch.error(
            owner, batch.roll(owner, F_GRID_PERMILLE[index], layout)
        )
        best = np.argmin(sse[todo], axis=1)
        open_ = ~_settled(sse[todo], stalls[todo], best)
        todo, best, half = todo[open_], best[open_], 2 * half
        low, high = np.maximum(best - half, 0), np.minimum(best + half, size - 1)
        # stopped short: fewer stalls, and with them the best, lie at a smaller f_eq
        stalled = stalls[todo, best] > 0
        fewer = coarse_stalls[todo] < stalls[todo, best][:, None]
        last = np.where(fewer.any(axis=1), coarse.size - 1 - np.argmax(fewer[:, ::-1], axis=1), 0)
        low = np.where(stalled, np.maximum(np.minimum(coarse[last] - 1, best - half), 0), low)
        high = np.where(stalled, best, high)
    return _refine(sse, np.argmin(sse, axis=1), batch.count)


def _settled(sse: FloatArray, stalls: IndexArray, best: IndexArray) -> BoolArray:
    """Whether each cut's best candidate so far is the best of the grid, shape (c,): both its
    neighbours rolled (or it is an end of the grid, which is not identified anyway), and no
    candidate at a smaller f_eq can reach more of its readings (none missed, or as many
    missed at the grid's first candidate).  ``sse`` [m^2/s^2] and ``stalls`` (-1: not
    rolled), shape (c, n_grid); ``best``: grid index, shape (c,)."""
    rows, last = np.arange(sse.shape[0]), sse.shape[1] - 1
    left = (best == 0) | np.isfinite(sse[rows, np.maximum(best - 1, 0)])
    right = (best == last) | np.isfinite(sse[rows, np.minimum(best + 1, last)])
    missed = stalls[rows, best]
    every = np.isfinite(sse).all(axis=1)  # all rolled: it is (whatever the assumptions)
    return left & right & ((missed == 0) | (stalls[:, 0] == missed)) | every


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
