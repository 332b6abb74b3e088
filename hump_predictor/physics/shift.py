"""Moving the last report point sample by sample: where each sample really ends its roll.

The coupling point of a cut is where the wagons standing on its track are, and the service
knows it only as well as its track fill estimate.  :func:`shift_last_point` takes an
ensemble run whose last report chainage is the expected coupling point and moves that
point by a per-sample offset: each sample is rolled on (offset > 0) or back (offset < 0)
from its state there over its own offset, on the last section's gradient, with the full
force balance (RK4 in distance on w = v^2, as the accurate method).  A sample that stops
before its shifted point has not arrived; one that had stopped short of the expected point
arrives where its shifted point lies before its stop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.physics import kernels
from hump_predictor.physics.arrays import BoolArray, FloatArray, IndexArray
from hump_predictor.physics.dynamics import EnsembleRun, acceleration, coefficients
from hump_predictor.physics.inputs import ModelLevel, SampleSet
from hump_predictor.physics.profile import Profile

_STEPS = 8  # RK4 steps over an offset: |offset| is at most a few tens of metres
_MIN_SPEED_MPS = 1e-3  # 1/v of the running time is taken at least at this speed


def shift_last_point(
    run: EnsembleRun,
    profile: Profile,
    samples: SampleSet,
    offsets_m: FloatArray,
    gravity_mps2: float,
) -> EnsembleRun:
    """The run with its last report point moved by ``offsets_m``, sample by sample.

    Parameters
    ----------
    run : EnsembleRun
        n samples over ``profile``'s k report chainages; its last column is the point moved.
    profile : Profile
        The profile ``run`` was integrated over; the gradient and extra resistance of the
        section of its last report point hold over the offsets.
    samples : SampleSet
        The n samples' inputs (the run's).
    offsets_m : ndarray, shape (n,)
        Where each sample's point lies relative to the last report chainage [m]; finite.
    gravity_mps2 : float
        g [m/s^2].

    Returns
    -------
    EnsembleRun
        Speed, time and arrival of the last column at each sample's shifted point;
        ``stop_chainage_m`` of the samples that now stop before it.  Other columns unchanged.
    """
    n = samples.size
    offsets = np.asarray(offsets_m, dtype=float)
    if offsets.shape != (n,) or not np.all(np.isfinite(offsets)):
        raise InputError("offsets_m", offsets.shape, "m", f"{n} finite offsets")
    if run.chainage_m.size > 1 and np.any(run.chainage_m[-1] + offsets <= run.chainage_m[-2]):
        raise InputError(
            "offsets_m",
            float(offsets.min()),
            "m",
            f"> {run.chainage_m[-2] - run.chainage_m[-1]:g}: no shifted point before the "
            "previous report point",
        )
    # the section the last report point lies on (its end, if it is a boundary): only its
    # coefficients are needed
    bounds = profile.boundaries_m
    section = int(np.clip(np.searchsorted(bounds, run.chainage_m[-1]) - 1, 0, bounds.size - 2))
    coef = coefficients(profile, samples, ModelLevel.WIND, gravity_mps2, np.array([section]))
    a_static = coef.a_static[:, 0]
    wind = coef.wind_mps
    if run.wind_mps is not None:  # the wind each sample met there, where it arrived
        wind = np.where(np.isfinite(run.wind_mps[:, -1]), run.wind_mps[:, -1], wind)
    last_m = float(run.chainage_m[-1])
    v0 = run.speed_mps[:, -1].astype(float)
    t0 = run.time_s[:, -1].astype(float)
    arrived0 = np.isfinite(v0)

    def slope(w: FloatArray) -> FloatArray:  # dw/ds = 2 a(v) [1/s^2]
        v = np.maximum(w, 0.0)
        rate = np.asarray(acceleration(np.sqrt(v, out=v), a_static, coef.drag, wind), np.float64)
        rate *= 2.0
        return rate

    # the samples that had stopped short start from their stop, at rest
    stop = np.where(arrived0, last_m, run.stop_chainage_m)
    start_w = np.where(arrived0, v0**2, 0.0)
    target = last_m + offsets
    reachable = arrived0 | (np.isfinite(stop) & (target <= stop))
    h = np.where(reachable, (target - stop) / _STEPS, 0.0)
    if kernels.available():  # the same roll, bit for bit, one pass a sample
        root, dt, stalled, stalled_at = kernels.shift_roll(
            start_w, h, stop, a_static, coef.drag, wind, _STEPS, _MIN_SPEED_MPS
        )
    else:
        root, dt, stalled, stalled_at = _roll(start_w, h, stop, slope)
    arrived = reachable & ~stalled
    speed = run.speed_mps.astype(float)  # copies
    time = run.time_s.astype(float)
    v_new = root
    # a sample that had stopped short: its time at rest is not known, so its time at the
    # shifted point comes from its last report point, at the mean of the two speeds
    last_t, last_v, last_c = _last_reported(run)
    from_last = last_t + 2.0 * (target - last_c) / np.maximum(last_v + v_new, _MIN_SPEED_MPS)
    # backwards (h < 0) the sample got there earlier, but after it passed the previous
    # report point: where the last section's gradient does not hold back there, w can reach
    # 0 backwards and the RK4 running time bounds nothing, so the time is kept above a
    # floor between the two points (a strict order along the route, as the guard demands)
    share = (target - last_c) / np.maximum(last_m - last_c, 1e-9)
    floor = last_t + 0.5 * share * (t0 - last_t)
    onward = np.where(h < 0, np.fmax(t0 - dt, floor), t0 + dt)
    speed[:, -1] = np.where(arrived, v_new, np.nan)
    time[:, -1] = np.where(arrived, np.where(arrived0, onward, from_last), np.nan)
    arrived_cols = run.arrived.copy()
    arrived_cols[:, -1] = arrived
    new_stop = np.where(stalled, stalled_at, run.stop_chainage_m)
    new_stop = np.where(arrived, np.nan, new_stop)
    return replace(
        run,
        speed_mps=speed.astype(run.speed_mps.dtype, copy=False),
        time_s=time,
        arrived=arrived_cols,
        stop_chainage_m=new_stop,
    )


def _roll(
    start_w: FloatArray,
    h: FloatArray,
    stop: FloatArray,
    slope: Callable[[FloatArray], FloatArray],
) -> tuple[FloatArray, FloatArray, BoolArray, FloatArray]:
    """Each sample rolled from ``start_w`` [m^2/s^2] at ``stop`` [m] over _STEPS RK4 steps of
    ``h`` [m] (negative: backwards), ``slope`` giving dw/ds [1/s^2]: its speed at the end,
    the running time [s], and whether (and where [m]) a sample's w reached 0 forwards, which
    stops its time there.  The numpy path of :func:`~hump_predictor.physics.kernels.shift_roll`.
    """
    n = start_w.size
    half, forward, two_h = 0.5 * h, h > 0, 2.0 * np.abs(h)  # the same every step
    w = start_w
    root = np.sqrt(w)  # sqrt(w) at each step's start: the previous step's end
    dt = np.zeros(n)
    stalled = np.zeros(n, dtype=bool)
    stalled_at = np.full(n, np.nan)
    for step in range(_STEPS):
        k1 = slope(w)
        k2 = slope(w + half * k1)
        k3 = slope(w + half * k2)
        k4 = slope(w + h * k3)
        w_new = w + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0
        # forwards the speed can reach 0 within the step: the sample stops there
        ends = ~stalled & forward & (w_new <= 0.0)
        if ends.any():
            # w falls about linearly to 0 over the step: stop where it does
            share = np.clip(w[ends] / np.maximum(w[ends] - w_new[ends], 1e-12), 0.0, 1.0)
            stalled_at[ends] = stop[ends] + h[ends] * (step + share)
            stalled |= ends
        w_new = np.maximum(w_new, 0.0)
        # w is nearly linear in s over a step (drag is small at yard speeds), and for a
        # linear w the running time is exactly 2 h / (v0 + v1), even as v -> 0
        root_new = np.sqrt(w_new)
        v_sum = np.maximum(root + root_new, _MIN_SPEED_MPS)
        dt += np.where(stalled, 0.0, two_h / v_sum)
        w, root = w_new, root_new
    return root, dt, stalled, stalled_at


def _last_reported(run: EnsembleRun) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Each sample's time [s], speed [m/s] and chainage [m] at the last report point it
    reached before the last one, each shape (n,) (NaN where it reached none)."""
    t = run.time_s[:, :-1]
    anywhere, last = last_passed(np.isfinite(t))
    rows = np.arange(t.shape[0])
    nan = np.full(t.shape[0], np.nan)
    return (
        np.where(anywhere, t[rows, last], nan),
        np.where(anywhere, run.speed_mps[rows, last].astype(float), nan),
        np.where(anywhere, run.chainage_m[last], nan),
    )


def last_passed(passed: BoolArray) -> tuple[BoolArray, IndexArray]:
    """Each sample's last report point passed: ``passed`` (n, k), True where a sample passed
    a point, gives whether it passed any, shape (n,), and the index of the last (0 where
    none), shape (n,).

    A sample passes a run of report points, from the first after its start until it stops
    (or the end): its last is that run's first (the first any sample passed) + its count.
    """
    first = next((c for c in range(passed.shape[1]) if passed[:, c].any()), 0)
    # the counts as a float32 product: numpy's reductions along short rows are slow
    count = (passed.astype(np.float32) @ np.ones(passed.shape[1], np.float32)).astype(np.intp)
    anywhere = count > 0
    return anywhere, np.where(anywhere, first + count - 1, 0)
