"""``mc --samples 100000 --json`` end to end against the paper's per-sample loop; prints figures.

Side by side in one process: the whole ``hump-predictor mc --samples N --json`` command
(sampling, integration, percentiles, the Spearman table of every input against speed, time
and energy at every chainage, the JSON text) on the paper's section with its Table 4
distributions, against the paper's explicit scheme written one sample at a time
(:func:`hump_predictor.paper.benchmark.per_sample_loop`), timed on ``--loop-samples`` of the
same samples and scaled per sample.  Also the largest difference of the Spearman table from
``scipy.stats.spearmanr`` (ties averaged; stalled samples tie at 0 m/s) on that run.
Figures are printed, never asserted: the machine is shared.

Usage: python benchmarks/mc_speed.py [--samples 100000] [--loop-samples 1000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import time
from dataclasses import fields

import numpy as np
from scipy import stats

from hump_predictor.cli.main import main as cli_main
from hump_predictor.paper.benchmark import per_sample_loop
from hump_predictor.paper.studies import table4_spec
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.physics.profile import paper_profile
from hump_predictor.uncertainty.ensemble import simulate as simulate_ensemble
from hump_predictor.uncertainty.ensemble import summarise


def _subset(samples: SampleSet, count: int) -> SampleSet:
    values = {
        f.name: np.broadcast_to(getattr(samples, f.name), (samples.size,))[:count]
        for f in fields(samples)
    }
    return SampleSet(**values)


def run(samples: int, loop_samples: int, repeat: int) -> dict[str, float]:
    times = []
    for _ in range(repeat):
        sink = io.StringIO()
        start = time.perf_counter()
        with contextlib.redirect_stdout(sink):
            code = cli_main(["mc", "--samples", str(samples), "--json"])
        times.append(time.perf_counter() - start)
        assert code == 0
        json.loads(sink.getvalue())
    profile, spec = paper_profile(), table4_spec()
    inputs, ensemble = simulate_ensemble(profile, spec, samples, 0)
    start = time.perf_counter()
    per_sample_loop(profile, _subset(inputs, loop_samples))
    loop_per_sample_s = (time.perf_counter() - start) / loop_samples
    # the Spearman table against scipy, ties averaged, stalled samples at 0 m/s
    summary = summarise(profile, ensemble, inputs, (5.0, 50.0, 95.0), 0)
    speed = np.where(ensemble.arrived, ensemble.speed_mps, 0.0)
    worst = 0.0
    for name, rho in summary.spearman["speed"].items():
        column = np.broadcast_to(getattr(inputs, name), (samples,))
        for j in range(speed.shape[1]):
            expected = stats.spearmanr(column, speed[:, j]).statistic
            if np.isfinite(expected):
                worst = max(worst, abs(float(rho[j]) - float(expected)))
    median_s = float(np.median(times))
    return {
        "samples": samples,
        "mc_json_median_s": median_s,
        "loop_samples": loop_samples,
        "loop_scaled_s": loop_per_sample_s * samples,
        "speedup_end_to_end": loop_per_sample_s * samples / median_s,
        "max_spearman_difference_vs_scipy": worst,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--loop-samples", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    data = run(args.samples, args.loop_samples, args.repeat)
    if args.json:
        print(json.dumps(data, indent=2))
        return
    print(
        f"mc --samples {data['samples']} --json, end to end: median "
        f"{data['mc_json_median_s']:.3f} s\n"
        f"paper per-sample loop: {data['loop_scaled_s']:.1f} s for {data['samples']} samples "
        f"(measured on {data['loop_samples']}, scaled)\n"
        f"speed-up end to end: {data['speedup_end_to_end']:.0f}x (target >= 300x)\n"
        f"Spearman table vs scipy.stats.spearmanr: max difference "
        f"{data['max_spearman_difference_vs_scipy']:.1e}"
    )


if __name__ == "__main__":
    main()
