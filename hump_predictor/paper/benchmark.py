"""Side-by-side speed and accuracy of three ways to run the ensemble.

1. ``per-sample loop``: the paper's explicit time-stepping written as a
   spreadsheet would do it, one sample at a time in plain Python scalars.
2. ``vectorised time-stepping``: the same scheme on arrays
   (:func:`~hump_predictor.physics.dynamics.integrate_time`).
3. ``engine``: RK4 in distance on a shared grid
   (:func:`~hump_predictor.physics.dynamics.integrate_distance`).

All three run in one process on the same samples; deviations are measured
against the engine at a 0.25 m step, which the tests check against scipy's
DOP853 at rtol 1e-12.

On the route tree, a release integrates only its own route: :func:`route_envelope` times the
10,000-sample release envelope on the longest route of the default yard through the service
(:meth:`~hump_predictor.service.predictor.Predictor.on_release`, with its exit-speed advice),
the same pieces as one plain :class:`~hump_predictor.physics.profile.Profile` integrated
directly with the same advisor, and the envelope alone at the fixed exit speeds, side by side.

Figures are printed, never asserted: the machines are shared and noisy.
"""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypedDict

import numpy as np

from hump_predictor.paper.studies import table4_spec
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.arrays import FloatArray
from hump_predictor.physics.dynamics import (
    SpeedCap,
    coefficients,
    integrate_distance,
    integrate_time,
)
from hump_predictor.physics.inputs import Loading, ModelLevel, SampleSet
from hump_predictor.physics.profile import Profile, default_yard, paper_profile
from hump_predictor.service.events import Release
from hump_predictor.service.predictor import Predictor
from hump_predictor.service.routing import CutPlan, plan_cut
from hump_predictor.uncertainty.ensemble import EnsembleSpec, run_ensemble, simulate, summarise

MOVING_MPS = 0.3  # below this a cut is crawling to a stop; its error is reported apart


class MethodFigures(TypedDict):
    """One method's row of a case: time [s], speed-up [-], deviations [m/s]."""

    method: str
    measured_samples: int
    seconds: float
    speedup_vs_loop: float
    max_deviation_mps: float
    max_deviation_moving_mps: float


class CaseFigures(TypedDict):
    """One profile and ensemble size, with a row per method."""

    case: str
    samples: int
    chainages: int
    rows: list[MethodFigures]


class LatencyFigures(TypedDict):
    """Wall time of a full envelope [ms]."""

    median: float
    p90: float


class RouteFigures(TypedDict):
    """The release envelope on one route of the yard, by the service and directly.

    Times are wall times of one envelope [ms]; ``ratio`` is service / direct [-];
    ``max_p50_speed_difference_mps`` compares the two envelopes' P50 speeds [m/s] (both at
    the same exit rules of the advisor); ``envelope_alone_ms`` is the same ensemble at the
    fixed exit speeds without an advisor, and ``advice_ratio`` service / envelope alone
    (medians) [-]: what the advice costs.
    """

    track: str
    route_length_m: float
    coupling_chainage_m: float
    chainages: int
    samples: int
    service_ms: LatencyFigures
    direct_ms: LatencyFigures
    ratio: float
    max_p50_speed_difference_mps: float
    envelope_alone_ms: LatencyFigures
    advice_ratio: float


class AdviceAccuracy(TypedDict):
    """The window limits behind the advice against their converged reference.

    Per retarder of the route (route order), the largest difference [m/s] of the per-sample
    exit-speed limits (:func:`~hump_predictor.physics.backward.integrate_backward`: the
    exit speed at which the sample meets the upper and the lower target) between the
    engine's settings (float32, ``ensemble.step_m``) and a float64 run at a 0.25 m step,
    over the samples whose limit is >= 0.3 m/s.  A window end is an order statistic of
    these limits less the control errors, so it moves by at most as much.  Two releases:
    with a measured wind (``measured_wind``: 3 m/s across the track, steady) and with none
    (``fallback_wind``: the node's fallback, sigma ``wind.fallback_sigma_mps``, whose
    strongest tailwinds make cuts crawl between the group and the track retarder).
    """

    retarders: list[str]
    measured_wind: list[float]
    fallback_wind: list[float]
    samples: int


class Benchmarks(TypedDict):
    """Every figure of ``hump-predictor bench``, keyed as ``--json`` prints it."""

    cases: list[CaseFigures]
    envelope_10000_single_route_ms: LatencyFigures
    route_envelope_10000: RouteFigures
    advice_accuracy: AdviceAccuracy
    peak_rss_mb_100000_samples: float


def per_sample_loop(profile: Profile, samples: SampleSet, dt_s: float = 0.01) -> FloatArray:
    """Speed of each sample at the last report chainage by the paper's scheme, in scalar
    code, as a spreadsheet column would compute it.

    Parameters
    ----------
    profile : Profile
        Sections and report chainages.
    samples : SampleSet
        n samples.
    dt_s : float
        Time step [s].

    Returns
    -------
    ndarray, shape (n,)
        Speed at the last report chainage [m/s]; NaN where the sample stops first.
    """
    coef = coefficients(profile, samples, ModelLevel.WIND, 9.81)
    edges = profile.boundaries_m.tolist()
    end = float(profile.chainage_m[-1])
    out = np.full(samples.size, np.nan)
    for i in range(samples.size):
        a_sections = coef.a_static[i].tolist()
        drag, wind = float(coef.drag[i]), float(coef.wind_mps[i])
        s, v, section = 0.0, float(samples.release_speed_mps[i]), 0
        while v > 0.0:
            while s >= edges[section + 1] and section < len(a_sections) - 1:
                section += 1
            q = v - wind
            v_new = v + (a_sections[section] - drag * q * abs(q)) * dt_s
            s_new = s + v_new * dt_s
            if s_new >= end:
                out[i] = v + (end - s) / (s_new - s) * (v_new - v)
                break
            s, v = s_new, v_new
    return out


@dataclass(frozen=True)
class Row:
    """One method's figures: time [s], deviations from the reference [m/s]."""

    method: str
    samples: int
    measured_samples: int
    seconds: float
    max_deviation_mps: float
    max_deviation_moving_mps: float

    @property
    def seconds_full(self) -> float:
        """Time for all samples [s], scaled linearly when only a subset was measured."""
        return self.seconds * self.samples / self.measured_samples


def _timed(func: Callable[[], FloatArray], repeat: int) -> tuple[float, FloatArray]:
    """Best wall time [s] of ``repeat`` >= 1 calls of ``func``, and its last result."""
    start = time.perf_counter()
    result = func()
    best = time.perf_counter() - start
    for _ in range(repeat - 1):
        start = time.perf_counter()
        result = func()
        best = min(best, time.perf_counter() - start)
    return best, result


def compare(
    profile: Profile, spec: EnsembleSpec, samples: int, loop_samples: int, seed: int = 1
) -> list[Row]:
    """Run the three methods on the same ``samples`` draws and return their figures.

    The per-sample loop runs on the first ``loop_samples`` draws only; its time
    is scaled to the full count (it is linear in the count by construction).
    ``seed`` fixes the draws from ``spec``; returns one row per method.
    """
    inputs = spec.sample(np.random.default_rng(seed), samples)
    reference = integrate_distance(profile, inputs, step_m=0.25, state_dtype=np.float64).speed_mps[
        :, -1
    ]

    def deviation(values: FloatArray, count: int) -> tuple[float, float]:
        """Largest |error| over all arriving samples, and over those at >= 0.3 m/s."""
        ref = reference[:count]
        if not np.array_equal(np.isfinite(values), np.isfinite(ref)):
            return float("inf"), float("inf")  # disagreement on which samples arrive
        both = np.isfinite(ref)
        error = np.abs(values[both] - ref[both])
        moving = ref[both] >= MOVING_MPS
        return float(np.max(error, initial=0.0)), float(np.max(error[moving], initial=0.0))

    subset = inputs.take(slice(0, loop_samples))
    t_loop, v_loop = _timed(lambda: per_sample_loop(profile, subset), 1)
    t_vec, v_vec = _timed(lambda: integrate_time(profile, inputs).speed_mps[:, -1], 1)
    t_eng, v_eng = _timed(lambda: integrate_distance(profile, inputs).speed_mps[:, -1], 7)
    return [
        Row(
            "per-sample loop (paper, dt 0.01 s)",
            samples,
            loop_samples,
            t_loop,
            *deviation(v_loop, loop_samples),
        ),
        Row(
            "vectorised time-stepping (dt 0.01 s)",
            samples,
            samples,
            t_vec,
            *deviation(v_vec, samples),
        ),
        Row("engine (RK4 in distance)", samples, samples, t_eng, *deviation(v_eng, samples)),
    ]


def envelope_latency(
    profile: Profile, spec: EnsembleSpec, samples: int, repeat: int = 21
) -> FloatArray:
    """Wall times [s] of full envelopes (sampling, integration, percentiles), shape (repeat,)."""
    times = []
    for seed in range(repeat):
        start = time.perf_counter()
        run_ensemble(profile, spec, samples, seed, with_spearman=False)
        times.append(time.perf_counter() - start)
    return np.asarray(times)


def route_envelope(samples: int = 10_000, repeat: int = 21) -> RouteFigures:
    """The release envelope on the longest route of the default yard, three ways, interleaved.

    ``service``: :meth:`Predictor.on_release` of a loaded cut to that track on the node's
    defaults, which advise every retarder's exit speed (``decision.advice_policy`` =
    ``highest``): admission, wind, the cut's plan from the track fill, its ensemble over the
    route only with the advisor's exit rules, percentiles, advice, decisions, the guard; one
    fresh predictor per repetition, so every release finds the same free length.
    ``direct``: the same pieces as one plain Profile: the release's input distributions
    (:meth:`Predictor.spec_for`), sampled and integrated with the same
    :class:`~hump_predictor.service.advice.Advisor`'s exit rules
    (:func:`~hump_predictor.uncertainty.ensemble.simulate`), then summarised
    (:func:`~hump_predictor.uncertainty.ensemble.summarise`) with the same seed: like with
    like, so ``max_p50_speed_difference_mps`` is the service's own error.
    ``envelope_alone``: the same ensemble with the fixed exit speeds
    (``decision.retarder_exit_speeds_mps`` as plain caps) and no advisor: the cost of the
    advice is ``advice_ratio`` = service / envelope alone.

    Parameters
    ----------
    samples : int
        Ensemble size [-].
    repeat : int
        Envelopes timed each way, >= 1.
    """
    from hump_predictor.service.advice import Advisor

    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": samples})
    yard = config.yard
    track = max(yard.tracks, key=lambda t: yard.route(t).length_m)
    service_s, direct_s, alone_s = [], [], []
    difference = 0.0
    coupling_m, chainages = float("nan"), 0
    for i in range(repeat):
        stamp_s = 1_000.0 + i
        cut = Release(
            stamp_s, f"B{i}", i + 1, 0.8, 68_000.0, 1, Loading.LOADED, destination_track=track
        )
        predictor = Predictor(config, start_s=0.0)
        plan = _release_plan(predictor, config, track, stamp_s)
        wind = predictor.wind.estimate(stamp_s)
        seed = (config.ensemble.seed, cut.sequence)
        start = time.perf_counter()
        outcome = predictor.on_release(cut, stamp_s)
        service_s.append(time.perf_counter() - start)

        # each sample couples at its own offset, as in the service (the same draws)
        offsets, _ = predictor._coupling_offsets(plan, samples, (*seed, 7), cut.cut_id)

        def advised(
            inputs: SampleSet,
            plan: CutPlan = plan,
            seed: tuple[int, int] = seed,
            offsets: FloatArray = offsets,
        ) -> dict[int, SpeedCap]:
            advisor = Advisor(
                plan,
                inputs,
                config.decision,
                seed,
                config.physics.gravity_mps2,
                config.ensemble.step_m,
                coupling_offsets_m=offsets,
            )
            return advisor.caps()

        start = time.perf_counter()
        spec = predictor.spec_for(cut, wind)
        inputs, run = simulate(
            plan.profile,
            spec,
            samples,
            seed,
            step_m=config.ensemble.step_m,
            speed_caps_mps=advised,
            gravity_mps2=config.physics.gravity_mps2,
            wind_process=wind.process,
        )
        run = predictor._spread_coupling(plan, inputs, run, offsets)
        summary = summarise(plan.profile, run, None, (5.0, 50.0, 95.0), seed)
        direct_s.append(time.perf_counter() - start)
        start = time.perf_counter()
        _, alone = simulate(
            plan.profile,
            spec,
            samples,
            seed,
            step_m=config.ensemble.step_m,
            speed_caps_mps=plan.speed_caps_mps,
            gravity_mps2=config.physics.gravity_mps2,
            wind_process=wind.process,
        )
        summarise(plan.profile, alone, None, (5.0, 50.0, 95.0), seed)
        alone_s.append(time.perf_counter() - start)
        assert outcome.envelope is not None, outcome.problems or outcome.detail
        difference = max(
            difference,
            float(np.max(np.abs(outcome.envelope.speed_mps[1] - summary.speed_mps[1]))),
        )
        coupling_m, chainages = plan.coupling_chainage_m, len(plan.profile.chainages)
    service, direct = _latency(np.asarray(service_s)), _latency(np.asarray(direct_s))
    envelope_alone = _latency(np.asarray(alone_s))
    return {
        "track": track,
        "route_length_m": yard.route(track).length_m,
        "coupling_chainage_m": coupling_m,
        "chainages": chainages,
        "samples": samples,
        "service_ms": service,
        "direct_ms": direct,
        "ratio": service["median"] / direct["median"],
        "max_p50_speed_difference_mps": difference,
        "envelope_alone_ms": envelope_alone,
        "advice_ratio": service["median"] / envelope_alone["median"],
    }


def _release_plan(
    predictor: Predictor, config: PredictorConfig, track: str, stamp_s: float
) -> CutPlan:
    """The plan the service makes for a release to ``track`` at ``stamp_s`` [s]: its route
    and the coupling point from ``predictor``'s track fill."""
    fill = predictor.fill.estimate(track, stamp_s)
    return plan_cut(
        config.yard.route(track),
        fill.free_length_m - fill.pending_length_m,
        config.track.safety_margin_m,
        config.decision.retarder_exit_speeds_mps,
    )


def advice_accuracy(samples: int = 10_000, reference_step_m: float = 0.25) -> AdviceAccuracy:
    """:class:`AdviceAccuracy` of a loaded cut's release on the longest route of the
    default yard, its samples coupling at their own offsets as in the service."""
    names, measured = _limit_differences(samples, reference_step_m, True)
    _, fallback = _limit_differences(samples, reference_step_m, False)
    return {
        "retarders": names,
        "measured_wind": measured,
        "fallback_wind": fallback,
        "samples": samples,
    }


def _limit_differences(
    samples: int, reference_step_m: float, measured_wind: bool
) -> tuple[list[str], list[float]]:
    from hump_predictor.physics.backward import integrate_backward
    from hump_predictor.physics.dynamics import coefficients
    from hump_predictor.service.events import WindSample

    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": samples})
    yard, dec = config.yard, config.decision
    track = max(yard.tracks, key=lambda t: yard.route(t).length_m)
    cut = Release(1_000.0, "A1", 1, 0.8, 68_000.0, 1, Loading.LOADED, destination_track=track)
    predictor = Predictor(config, start_s=0.0)
    for i in range(60 if measured_wind else 0):
        stamp_s = cut.stamp_s - 60.0 + i
        predictor.on_wind(WindSample(stamp_s, "a", 3.0, 90.0, float("nan")), stamp_s)
    plan = _release_plan(predictor, config, track, cut.stamp_s)
    seed = (config.ensemble.seed, cut.sequence)
    spec = predictor.spec_for(cut, predictor.wind.estimate(cut.stamp_s))
    inputs, _ = simulate(plan.profile, spec, samples, seed, speed_caps_mps=plan.speed_caps_mps)
    offsets, _ = predictor._coupling_offsets(plan, samples, (*seed, 7), cut.cut_id)
    coef = coefficients(plan.profile, inputs, ModelLevel.WIND, config.physics.gravity_mps2)
    retarders = plan.route.retarders
    out = []
    for i, retarder in enumerate(retarders):
        last = i == len(retarders) - 1
        if last:
            targets = [dec.max_coupling_speed_mps, 0.0]
            end_m = plan.coupling_chainage_m
        else:  # the next braking position's exit-speed range as the targets
            after = retarders[i + 1].position
            assert after is not None
            targets = [
                dec.retarder_max_exit_speed_mps[after],
                dec.retarder_min_exit_speed_mps[after],
            ]
            end_m = retarders[i + 1].chainage_m
        target = np.broadcast_to(np.array(targets)[:, None], (2, samples))
        own = offsets if last else None
        args = (plan.profile, coef, retarder.chainage_m, end_m, target)
        engine = integrate_backward(*args, step_m=config.ensemble.step_m, end_offsets_m=own)
        reference = integrate_backward(
            *args, step_m=reference_step_m, end_offsets_m=own, state_dtype=np.float64
        )
        moving = reference >= 0.3
        out.append(float(np.max(np.abs(engine - reference)[moving], initial=0.0)))
    return [r.name for r in retarders], out


def _latency(seconds: FloatArray) -> LatencyFigures:
    """Median and p90 [ms] of wall times [s]."""
    return {
        "median": float(np.median(seconds) * 1e3),
        "p90": float(np.percentile(seconds, 90) * 1e3),
    }


def run_benchmarks(quick: bool = False) -> Benchmarks:
    """Every figure of ``hump-predictor bench``; ``quick`` measures fewer loop samples."""
    spec = table4_spec()
    cases = [
        ("paper 60 m section", paper_profile(), 3500, 500 if quick else 3500),
        ("single route (0.1), 8 chainages", default_yard(), 10_000, 200 if quick else 1000),
    ]
    figures: list[CaseFigures] = []
    for name, profile, n, loop_n in cases:
        rows = compare(profile, spec, n, loop_n)
        base = rows[0].seconds_full
        figures.append(
            {
                "case": name,
                "samples": n,
                "chainages": len(profile.chainages),
                "rows": [
                    {
                        "method": r.method,
                        "measured_samples": r.measured_samples,
                        "seconds": r.seconds_full,
                        "speedup_vs_loop": base / r.seconds_full,
                        "max_deviation_mps": r.max_deviation_mps,
                        "max_deviation_moving_mps": r.max_deviation_moving_mps,
                    }
                    for r in rows
                ],
            }
        )
    latency = envelope_latency(default_yard(), spec, 10_000, 7 if quick else 21)
    return {
        "cases": figures,
        "envelope_10000_single_route_ms": _latency(latency),
        "route_envelope_10000": route_envelope(10_000, 7 if quick else 21),
        "advice_accuracy": advice_accuracy(2_000 if quick else 10_000),
        "peak_rss_mb_100000_samples": peak_rss_mb(100_000),
    }


def peak_rss_mb(samples: int) -> float:
    """Peak resident memory [MB] of a fresh process that runs one ``samples`` ensemble
    with rank correlations on the single route of 0.1 (imports included)."""
    code = (
        "import resource\n"
        "from hump_predictor.uncertainty.ensemble import run_ensemble\n"
        "from hump_predictor.physics.profile import default_yard\n"
        "from hump_predictor.paper.studies import table4_spec\n"
        f"run_ensemble(default_yard(), table4_spec(), {int(samples)}, 0)\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600
    )
    return int(out.stdout.split()[-1]) / 1024.0


def format_benchmarks(data: Benchmarks) -> str:
    """Plain-text table of :func:`run_benchmarks`."""
    lines = []
    for case in data["cases"]:
        lines.append(f"{case['case']}: {case['samples']} samples, {case['chainages']} chainages")
        lines.append(
            f"  {'method':38} {'time [s]':>9} {'speed-up':>9} {'max dev [m/s]':>13}"
            f" {'at >=0.3 m/s':>13}"
        )
        for r in case["rows"]:
            note = (
                ""
                if r["measured_samples"] == case["samples"]
                else (f"  (measured on {r['measured_samples']}, scaled)")
            )
            lines.append(
                f"  {r['method']:38} {r['seconds']:9.4f} {r['speedup_vs_loop']:8.0f}x "
                f"{r['max_deviation_mps']:13.2e} {r['max_deviation_moving_mps']:13.2e}"
                f"{note}"
            )
    env = data["envelope_10000_single_route_ms"]
    lines.append(
        f"10,000-sample envelope on the single route of 0.1 (340 m): median "
        f"{env['median']:.1f} ms, p90 {env['p90']:.1f} ms"
    )
    route = data["route_envelope_10000"]
    service, direct = route["service_ms"], route["direct_ms"]
    lines += [
        f"{route['samples']:,}-sample release envelope on track {route['track']} of the "
        f"default yard (route {route['route_length_m']:.0f} m, coupling point at "
        f"{route['coupling_chainage_m']:.1f} m, {route['chainages']} chainages):",
        f"  {'service with advice (on_release)':38} median {service['median']:6.1f} ms, "
        f"p90 {service['p90']:6.1f} ms",
        f"  {'same pieces, same advisor, one Profile':38} median {direct['median']:6.1f} ms, "
        f"p90 {direct['p90']:6.1f} ms",
        f"  {'envelope alone (fixed exit speeds)':38} median "
        f"{route['envelope_alone_ms']['median']:6.1f} ms, p90 "
        f"{route['envelope_alone_ms']['p90']:6.1f} ms",
        f"  service / direct: {route['ratio']:.3f} (medians); P50 speeds differ by at most "
        f"{route['max_p50_speed_difference_mps']:.1e} m/s; with advice / envelope alone: "
        f"{route['advice_ratio']:.2f}",
    ]
    accuracy = data["advice_accuracy"]
    lines.append(
        f"advice: window limits of {accuracy['samples']:,} samples against float64 at 0.25 m, "
        "largest difference at >= 0.3 m/s:"
    )
    for title, limits in (
        ("measured wind", accuracy["measured_wind"]),
        ("fallback wind", accuracy["fallback_wind"]),
    ):
        values = zip(accuracy["retarders"], limits, strict=True)
        lines.append(f"  {title:14} " + ", ".join(f"{n} {v:.1e} m/s" for n, v in values))
    lines.append(
        "peak RSS of a 100,000-sample ensemble with rank correlations: "
        f"{data['peak_rss_mb_100000_samples']:.0f} MB"
    )
    return "\n".join(lines)
