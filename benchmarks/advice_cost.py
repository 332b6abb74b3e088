"""What the exit-speed advice adds to one envelope (issue 13: at most 5 ms for 10,000 samples).

For releases to each track of the default yard (the longest route included), with the node's
default 10,000 samples, it times side by side, median of ``--repeats`` runs each:

* ``engine``: the ensemble integrated with the retarders as plain caps at the fixed exit
  speeds (``decision.retarder_exit_speeds_mps``): the envelope's integration without advice;
* ``engine + advice``: the same draws integrated with the Advisor's rules (its windows by
  backward integration from the coupling point, then the choice at each retarder): what the
  node does for every release;
* ``advisor alone``: building the Advisor (every window of the route) and its energies;
* ``envelope (service)``: a whole ``Predictor.on_release``, percentiles, flags and catch-up
  check included, with ``decision.advice_policy`` ``highest`` (the default).

Run: .venv/bin/python benchmarks/advice_cost.py [--samples 10000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections.abc import Callable

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import SpeedCap
from hump_predictor.physics.inputs import Loading, SampleSet
from hump_predictor.service.advice import Advisor
from hump_predictor.service.events import Release, WindSample
from hump_predictor.service.predictor import Predictor
from hump_predictor.uncertainty.ensemble import simulate

T0 = 1_800_000_000.0


def _median_ms(work: Callable[[], object], repeats: int) -> float:
    work()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        work()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def _time_track(
    config: PredictorConfig, predictor: Predictor, track: str, n: int, samples: int, repeats: int
) -> tuple[float, float, float, float, float]:
    """Route length [m] and the four timings [ms] of one release to ``track``."""
    dec = config.decision
    cut = Release(
        T0 + 40, f"B{n}", n + 1, 1.2, 60_000.0, 2, Loading.LOADED, destination_track=track
    )
    wind = predictor.wind.estimate(cut.stamp_s)
    spec = predictor.spec_for(cut, wind)
    plan, _, _ = predictor._plan(track, cut.stamp_s, cut.wagon_count * config.track.wagon_length_m)
    seed = (config.ensemble.seed, n + 1)
    step_m, gravity, process = config.ensemble.step_m, config.physics.gravity_mps2, wind.process

    def plain() -> object:
        return simulate(
            plan.profile,
            spec,
            samples,
            seed,
            speed_caps_mps=plan.speed_caps_mps,
            step_m=step_m,
            gravity_mps2=gravity,
            wind_process=process,
        )

    def advised() -> object:
        made: list[Advisor] = []

        def caps(drawn: SampleSet) -> dict[int, SpeedCap]:
            made.append(Advisor(plan, drawn, dec, seed, config.physics.gravity_mps2))
            return made[0].caps()

        out = simulate(
            plan.profile,
            spec,
            samples,
            seed,
            speed_caps_mps=caps,
            step_m=step_m,
            gravity_mps2=gravity,
            wind_process=process,
        )
        made[0].advice()
        return out

    inputs, _ = simulate(
        plan.profile,
        spec,
        samples,
        seed,
        speed_caps_mps=plan.speed_caps_mps,
        step_m=step_m,
        gravity_mps2=gravity,
        wind_process=process,
    )

    def advisor_alone() -> object:
        return Advisor(plan, inputs, dec, seed, config.physics.gravity_mps2)

    sequence = [0]

    def envelope() -> object:
        sequence[0] += 1
        fresh = Predictor(config, T0)
        for i in range(30):
            fresh.on_wind(WindSample(T0 + i, "a", 4.0, 20.0, math.nan), T0 + i)
        k = sequence[0]
        release = Release(
            T0 + 40, f"E{k}", k, 1.2, 60_000.0, 2, Loading.LOADED, destination_track=track
        )
        return fresh.on_release(release, T0 + 40)

    return (
        plan.route.length_m,
        _median_ms(plain, repeats),
        _median_ms(advised, repeats),
        _median_ms(advisor_alone, repeats),
        _median_ms(envelope, repeats),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": args.samples})
    dec = config.decision
    predictor = Predictor(config, T0)
    for i in range(30):
        predictor.on_wind(WindSample(T0 + i, "a", 4.0, 20.0, math.nan), T0 + i)
    print(
        f"advice cost, {args.samples} samples, median of {args.repeats} [ms]; "
        f"policy {dec.advice_policy!r}"
    )
    print(
        f"{'track':>5} {'route m':>8} {'engine':>8} {'engine+advice':>14} {'added':>7} "
        f"{'advisor alone':>14} {'envelope':>9}"
    )
    added = []
    for n, track in enumerate(config.yard.tracks):
        row = _time_track(config, predictor, track, n, args.samples, args.repeats)
        added.append(row[2] - row[1])
        print(
            f"{track:>5} {row[0]:>8.0f} {row[1]:>8.1f} {row[2]:>14.1f} "
            f"{row[2] - row[1]:>+7.1f} {row[3]:>14.1f} {row[4]:>9.1f}"
        )
    print(
        f"added by the advice: median {statistics.median(added):+.1f} ms, "
        f"largest {max(added):+.1f} ms (target: at most 5 ms)"
    )


if __name__ == "__main__":
    main()
