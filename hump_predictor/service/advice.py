"""Exit-speed advice: each retarder's feasible window, its advised exit speed and energy.

Windows
-------
A cut's coupling speed is monotone in the last retarder's exit speed, sample by sample, so
each sample has an exact exit speed at which it would couple at the limit and one at which it
would just reach the coupling point: both from integrating it backwards from the coupling
point (:func:`~hump_predictor.physics.backward.integrate_backward`).  The retarder leaves the
cut at ``advice + error`` (its control error, one normal draw per sample), so the window's
ends are order statistics of these limits less the errors, exact chance constraints:

* *high*: the largest advice with P(coupling speed > ``max_coupling_speed_mps``) <=
  ``max_overspeed_probability``;
* *low*: the smallest with P(stopping before the coupling point) <= ``max_stall_probability``;

then kept within the braking position's exit-speed range.  The window is empty (NaN at both
ends, NO_FEASIBLE_EXIT_SPEED) when low > high.

Allocation in series
--------------------
The last retarder before the coupling point controls the coupling speed.  Each earlier
retarder's window makes the next one able to do its work: *low* is the smallest exit speed
with which the cut enters the next retarder at least at that one's lower end (with
probability 1 - ``max_stall_probability``), *high* the largest with which the next retarder's
energy capacity still brings it down to its upper end (with probability 1 -
``max_overspeed_probability``).  Windows are computed backwards along the route, from the
coupling point; the advice is chosen forwards, as the cut reaches each retarder, from the
ensemble's entry speeds there.

Policies
--------
``decision.advice_policy``: ``highest`` (throughput: the upper end), ``middle``, ``lowest``,
each lowered to the speed the cut reaches with probability 1 - ``max_cannot_reach_probability``
(a retarder never accelerates a cut, so advising more only hides the cut's own speed) but never
below the window's lower end; ``fixed``: ``decision.retarder_exit_speeds_mps`` (the baseline).
``decision.empty_window_policy``, for an empty window: ``protect_coupling`` (the upper end, the
overspeed bound: damage at coupling is worse than a cut stopping short) or ``avoid_stall``
(the lower end), within the braking position's range and never lowered to the cut's speed:
below the overspeed bound's end a retarder would only add to the stops short, and an earlier
retarder's upper end is already the fastest the next one can still brake down.
RETARDER_CANNOT_REACH when P(entry speed < advice) exceeds ``max_cannot_reach_probability``:
for a feasible window, the cut enters it below its lower end that often.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.params.config import DecisionConfig
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.backward import integrate_backward
from hump_predictor.physics.dynamics import DEFAULT_STEP_M, SpeedCap, coefficients
from hump_predictor.physics.inputs import ModelLevel, SampleSet
from hump_predictor.physics.order import select
from hump_predictor.physics.yard import BrakingPosition, Route
from hump_predictor.service.envelope import RetarderAdvice, Status
from hump_predictor.service.routing import CutPlan
from hump_predictor.service.update import Posterior
from hump_predictor.uncertainty.ensemble import percentiles

ADVICE_STREAM = 0x41445649  # seed suffix of the control errors' draws ("ADVI")
EDGE_MARGIN_MPS = 2e-3
"""Each window end is moved this far inwards [m/s]: its own sample sits on the bound, and the
forward engine (float32, its own grid) may put it a hair beyond, which would flip the
envelope's OVERSPEED_RISK or STALL_RISK for a cut advised exactly at the bound.  Well inside the
0.01 m/s agreement of the inverse with forward bisection."""


@dataclass(frozen=True)
class Window:
    """One retarder's exit-speed window, before any policy.

    Attributes
    ----------
    low_mps, high_mps : float
        The chance-constraint ends within the braking position's range [m/s]; low > high
        when the window is empty.
    """

    low_mps: float
    high_mps: float

    @property
    def feasible(self) -> bool:
        """Some exit speed meets both bounds."""
        return self.low_mps <= self.high_mps


@dataclass
class _Choice:
    """What the engine's rule chose at one retarder (filled in during the run)."""

    advice_mps: float = math.nan
    energy_j: FloatArray = field(default_factory=lambda: np.zeros(0))
    cannot_reach: float = math.nan
    window: Window | None = None  # the window given the entry speeds (published)


class Advisor:
    """The advice of the retarders on a cut's route that lie ahead of ``start_chainage_m``.

    Built from the ensemble's samples: the windows are computed at once (backwards from the
    coupling point); :meth:`caps` gives the engine one rule per retarder, which chooses the
    advice from the entry speeds as the run reaches it and returns each sample's exit speed;
    after the run, :meth:`advice` and :meth:`status` report.

    Attributes
    ----------
    windows : dict of int to Window
        The window of each retarder ahead, by its position in ``plan.route.retarders``.
    control_error_mps : dict of int to ndarray, shape (n,)
        Each retarder's exit-speed error about its advice, per sample [m/s].

    Parameters
    ----------
    plan : CutPlan
        Route, profile and coupling point.
    inputs : SampleSet
        The n samples the run integrates, in its order.
    dec : DecisionConfig
        Limits, braking positions' ranges and capacities, policies.
    seed : tuple of int
        Entropy of the control errors' draws.
    gravity_mps2 : float
        g [m/s^2].
    step_m : float
        The engine's largest step [m].
    start_chainage_m : float
        Where the run starts [m]; retarders at or behind it keep ``previous``'s advice.
    previous : RetarderAdvice, optional
        The advice published before (an update keeps the entries of the retarders passed).
    coupling_offsets_m : ndarray, shape (n,), optional
        Where each sample couples relative to ``plan.coupling_chainage_m`` [m] (the track
        fill's error, :class:`~hump_predictor.service.coupling.CouplingError`): the last
        retarder's limits are each sample's at its own coupling point.  Default: all at it.
    windows : bool
        False: no windows (about half the work of an envelope), only with
        ``decision.advice_policy`` ``fixed``, whose exit speeds do not depend on them: the
        advice's window ends are NaN and no NO_FEASIBLE_EXIT_SPEED is judged.  For blind
        scoring, which scores the speeds only; a published envelope always has them.
    """

    def __init__(
        self,
        plan: CutPlan,
        inputs: SampleSet,
        dec: DecisionConfig,
        seed: Sequence[int],
        gravity_mps2: float = 9.81,
        step_m: float = DEFAULT_STEP_M,
        start_chainage_m: float = 0.0,
        previous: RetarderAdvice | None = None,
        coupling_offsets_m: FloatArray | None = None,
        windows: bool = True,
    ) -> None:
        if not windows:
            refuse_without_windows(dec)
        self._plan, self._dec, self._previous = plan, dec, previous
        self._offsets = coupling_offsets_m
        self._points = plan.route.retarders
        self._index = [plan.index(r.name) for r in self._points]
        self._chainage = np.array([r.chainage_m for r in self._points], dtype=float)
        self._ahead = [i for i, x in enumerate(self._chainage) if x > start_chainage_m]
        self._effective_mass = np.asarray(inputs.mass_kg) * (1.0 + np.asarray(inputs.kappa))
        rng = np.random.default_rng([*seed, ADVICE_STREAM, round(start_chainage_m * 1000)])
        n = inputs.size
        self.control_error_mps = {
            i: dec.retarder_control_sigma_mps[self._position(i)] * rng.standard_normal(n)
            for i in self._ahead
        }
        self._limits: dict[int, tuple[FloatArray, FloatArray]] = {}
        self._capacity_w: dict[int, FloatArray] = {}  # 2 E / m_eff per retarder [m^2/s^2]
        self.windows = self._windows(inputs, gravity_mps2, step_m) if windows else {}
        self._choices = {i: _Choice() for i in self._ahead}

    def _position(self, i: int) -> BrakingPosition:
        position = self._points[i].position
        assert position is not None  # a retarder always has one (yard validation)
        return position

    def _windows(self, inputs: SampleSet, gravity_mps2: float, step_m: float) -> dict[int, Window]:
        """Every window ahead, from the last retarder back (each needs the next one's)."""
        dec, profile = self._dec, self._plan.profile
        coef = coefficients(profile, inputs, ModelLevel.WIND, gravity_mps2)
        windows: dict[int, Window] = {}
        end_m = self._plan.coupling_chainage_m
        for i in reversed(self._ahead):
            last = i == len(self._points) - 1
            if last:  # the coupling speed's limit, and just reaching
                targets: FloatArray | float = np.array([dec.max_coupling_speed_mps, 0.0])
                targets = np.broadcast_to(np.asarray(targets)[:, None], (2, inputs.size))
            else:  # the next retarder's ends: reach its lower one, brake down to its upper one
                lower, upper = self._targets(windows[i + 1], self._position(i + 1))
                capacity = dec.retarder_energy_capacity_j[self._position(i + 1)]
                fastest = np.sqrt(upper**2 + 2.0 * capacity / self._effective_mass)
                targets = np.stack((np.minimum(fastest, 1e3), np.full(inputs.size, lower)))
                end_m = float(self._chainage[i + 1])
            limit_high, limit_low = integrate_backward(
                profile,
                coef,
                float(self._chainage[i]),
                end_m,
                targets,
                step_m=step_m,
                end_offsets_m=self._offsets if last else None,
            )
            self._limits[i] = (limit_high, limit_low)
            e = self.control_error_mps[i]
            high = _order_statistic(limit_high - e, dec.max_overspeed_probability)
            low = -_order_statistic(e - limit_low, dec.max_stall_probability)
            high, low = high - EDGE_MARGIN_MPS, low + EDGE_MARGIN_MPS
            position = self._position(i)
            windows[i] = Window(
                max(low, dec.retarder_min_exit_speed_mps[position]),
                min(high, dec.retarder_max_exit_speed_mps[position]),
            )
        return windows

    def window_at_entry(self, i: int, entry_mps: FloatArray) -> Window:
        """Retarder ``i``'s window once the entry speeds are known, shape (n,) [m/s].

        The same chance constraints as :attr:`windows`, with what the retarder cannot do
        counted first: a sample its energy capacity cannot bring down to its limit overspeeds
        whatever the advice, and one entering slower than its lower limit stops short; the
        rest of each bound's share is left to the advice.  This is what keeps the bounds
        honest in series, where an earlier retarder's own allowance would otherwise add to
        this one's.
        """
        dec, position = self._dec, self._position(i)
        limit_high, limit_low = self._limits[i]
        e = self.control_error_mps[i]
        n = entry_mps.size
        floor = self._braked_floor(i, entry_mps)
        over = floor > limit_high  # too fast for the capacity: overspeeds at any advice
        short = entry_mps < limit_low  # too slow already: stops short at any advice
        high = _order_statistic(
            (limit_high - e)[~over], dec.max_overspeed_probability, n, int(over.sum())
        )
        low = -_order_statistic(
            (e - limit_low)[~short], dec.max_stall_probability, n, int(short.sum())
        )
        return Window(
            max(low + EDGE_MARGIN_MPS, dec.retarder_min_exit_speed_mps[position]),
            min(high - EDGE_MARGIN_MPS, dec.retarder_max_exit_speed_mps[position]),
        )

    def _braked_floor(self, i: int, entry_mps: FloatArray) -> FloatArray:
        """The slowest exit [m/s] retarder ``i``'s energy capacity allows from ``entry_mps``
        [m/s], shape (n,): sqrt(max(v^2 - 2 E / m_eff, 0)); 2 E / m_eff kept per retarder."""
        capacity = self._capacity_w.get(i)
        if capacity is None:
            energy = self._dec.retarder_energy_capacity_j[self._position(i)]
            capacity = self._capacity_w[i] = 2.0 * energy / self._effective_mass
        return np.sqrt(np.maximum(entry_mps**2 - capacity, 0.0))

    def _targets(self, window: Window, position: BrakingPosition) -> tuple[float, float]:
        """The lower and upper end [m/s] a retarder at ``position`` works to: its window's,
        or for an empty window the empty-window policy's speed at both, within its range."""
        if window.feasible:
            return window.low_mps, window.high_mps
        choice = (
            window.low_mps if self._dec.empty_window_policy == "avoid_stall" else window.high_mps
        )
        choice = min(
            max(choice, self._dec.retarder_min_exit_speed_mps[position]),
            self._dec.retarder_max_exit_speed_mps[position],
        )
        return choice, choice

    def caps(self) -> dict[int, SpeedCap]:
        """The engine's exit rules, by report index, for the retarders ahead."""
        return {self._index[i]: self._rule(i) for i in self._ahead}

    def _rule(self, i: int) -> SpeedCap:
        dec, position = self._dec, self._position(i)

        def rule(entry_mps: FloatArray, time_s: FloatArray) -> FloatArray:
            del time_s  # the spacing at parting switches is checked by the catch-up
            entry = np.nan_to_num(entry_mps, nan=0.0)
            window = self.window_at_entry(i, entry) if i in self.windows else None
            if dec.advice_policy == "fixed":
                advice = dec.retarder_exit_speeds_mps[position]
            else:
                assert window is not None  # __init__ refuses a chosen advice without windows
                low, high = self._targets(window, position)
                if not window.feasible:  # the empty-window policy's end, as it is
                    advice = low
                else:
                    target = {"highest": high, "middle": 0.5 * (low + high), "lowest": low}[
                        dec.advice_policy
                    ]
                    reached = _linear_quantile(entry, dec.max_cannot_reach_probability)
                    advice = max(low, min(target, reached))
            aimed = np.maximum(advice + self.control_error_mps[i], 0.0)
            # a retarder removes at most its capacity; it never accelerates a cut
            floor = self._braked_floor(i, entry)
            exit_mps = np.minimum(entry, np.maximum(aimed, floor))
            choice = self._choices[i]
            choice.window = window
            choice.advice_mps = float(advice)
            choice.energy_j = 0.5 * self._effective_mass * (entry**2 - exit_mps**2)
            choice.cannot_reach = float(np.mean(entry < advice))
            return np.where(np.isfinite(entry_mps), exit_mps, np.nan)

        return rule

    def advice(self) -> RetarderAdvice:
        """The advice of every retarder on the route, after the run (route order)."""
        r = len(self._points)
        previous = self._previous
        kept = previous is not None and len(previous.name) == r
        out = {
            key: np.array(getattr(previous, key), dtype=float) if kept else np.full(r, np.nan)
            for key in ("advice_mps", "low_mps", "high_mps", "energy_p50_j", "energy_p95_j")
        }
        for i in self._ahead:
            choice = self._choices[i]
            window = choice.window or self.windows.get(i)
            if window is not None and window.feasible:
                out["low_mps"][i], out["high_mps"][i] = window.low_mps, window.high_mps
            else:  # an empty window, or none computed: NaN at both ends
                out["low_mps"][i] = out["high_mps"][i] = math.nan
            out["advice_mps"][i] = choice.advice_mps
            if choice.energy_j.size:
                p50, p95 = percentiles(choice.energy_j[:, None], (50.0, 95.0))[:, 0]
                out["energy_p50_j"][i], out["energy_p95_j"][i] = float(p50), float(p95)
        return RetarderAdvice(
            name=tuple(p.name for p in self._points),
            chainage_m=self._chainage.copy(),
            **out,
        )

    @property
    def used_windows(self) -> dict[int, Window]:
        """The window each retarder ahead chose its advice in (:meth:`window_at_entry`, once
        the run has reached it; :attr:`windows` before), by its position on the route; none
        without windows."""
        return {
            i: window
            for i in self._ahead
            if (window := self._choices[i].window or self.windows.get(i)) is not None
        }

    def status(self) -> Status:
        """NO_FEASIBLE_EXIT_SPEED and RETARDER_CANNOT_REACH of the retarders ahead."""
        status = Status.OK
        if any(not window.feasible for window in self.used_windows.values()):
            status |= Status.NO_FEASIBLE_EXIT_SPEED
        threshold = self._dec.max_cannot_reach_probability
        if any(self._choices[i].cannot_reach > threshold for i in self._ahead):
            status |= Status.RETARDER_CANNOT_REACH
        return status

    def cannot_reach_share(self) -> FloatArray:
        """P(entry speed < advice) at each retarder ahead [-], route order (NaN behind)."""
        out = np.full(len(self._points), np.nan)
        for i in self._ahead:
            out[i] = self._choices[i].cannot_reach
        return out


def refuse_without_windows(dec: DecisionConfig) -> None:
    """Advice without windows is only ``decision.advice_policy`` ``fixed``'s, whose exit
    speeds do not depend on them; raise InputError for any other policy."""
    if dec.advice_policy != "fixed":
        raise InputError(
            "decision.advice_policy",
            dec.advice_policy,
            "-",
            "fixed, for advice without exit-speed windows",
        )


def _linear_quantile(values: FloatArray, share: float) -> float:
    """The quantile ``share`` of ``values`` (m,) by linear interpolation between the order
    statistics at ``share`` (m - 1) (numpy.quantile's default, "linear"), any unit."""
    position = share * (values.size - 1)
    low = math.floor(position)
    pair = select(values, np.array([low, min(low + 1, values.size - 1)]))
    return float(pair[0] + (position - low) * (pair[1] - pair[0]))


def _order_statistic(
    values: FloatArray, share: float, total: int | None = None, lost: int = 0
) -> float:
    """The largest x with (#(values < x) + ``lost``) / ``total`` <= ``share``: the k-th
    smallest value, k = floor(share total) - lost (0-based); +inf when k >= the number of
    values, -inf when k < 0 (the lost samples alone exceed the share).  ``values`` shape
    (m,), any unit; ``total`` defaults to m."""
    total = values.size if total is None else total
    k = math.floor(share * total + 1e-9) - lost
    if k < 0:
        return -math.inf
    if k >= values.size:
        return math.inf
    return float(select(values, np.array([k]))[0])


def feq_precision_before_retarders(
    route: Route, readings: Sequence[tuple[float, Posterior]]
) -> dict[str, float]:
    """The precision of f_eq the posterior reaches before each retarder of ``route``.

    Parameters
    ----------
    route : Route
    readings : sequence of (float, Posterior)
        One cut's updates: the detector's chainage [m] and the posterior it gave, any order.

    Returns
    -------
    dict of str to float
        Per retarder name, the posterior standard deviation of f_eq [permille] after the
        last update from a detector before the retarder; the prior's without one (NaN
        without any reading).
    """
    ordered = sorted(readings, key=lambda item: item[0])
    prior = ordered[0][1].prior_std_permille if ordered else math.nan
    out = {}
    for retarder in route.retarders:
        before = [post for chainage, post in ordered if chainage < retarder.chainage_m]
        out[retarder.name] = before[-1].resistance_std_permille if before else prior
    return out
