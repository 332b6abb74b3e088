"""The engine's compiled loops against its numpy path, interleaved in one process; prints figures.

One predictor per path on the node's defaults (10,000 samples, the advice on every retarder,
a measured steady wind of 3 m/s across the track); releases of loaded and empty cuts to each
track in turn, each release predicted by both paths one after the other
(``HUMP_PREDICTOR_KERNELS`` switched between them, so both see the same machine load), the
envelopes compared bit for bit.  Also the first envelope of a fresh process each way, imports
included, and its peak RSS.  Figures are printed, never asserted: the machine is shared.

Usage: python benchmarks/kernels_ab.py [--samples 10000] [--releases 24]
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import time

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics import kernels
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor

T0 = 1_800_000_000.0
FIRST = """
import resource, time
start = time.perf_counter()
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Release
from hump_predictor.service.predictor import Predictor
p = Predictor(PredictorConfig.from_parameters(defaults()), 0.0)
p.on_release(Release(10.0, "A", 1, 1.2, 68000.0, 2, Loading.LOADED, destination_track="4"), 10.0)
print(time.perf_counter() - start, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def _predictor(samples: int) -> Predictor:
    predictor = Predictor(
        PredictorConfig.from_parameters({**defaults(), "ensemble.samples": samples}), T0
    )
    for i in range(60):
        predictor.on_wind(WindSample(T0 + i, "a", 3.0, 90.0, math.nan), T0 + i)
    for track in predictor.fill.tracks:  # half-full tracks: a near coupling point
        predictor.on_occupancy(Occupancy(T0 + 60, track, 400.0, 10), T0 + 60)
    return predictor


COMPILED = "c"  # any value but kernels.NUMPY: the compiled loops


def _first(mode: str) -> tuple[float, float]:
    env = {**os.environ, kernels.ENVIRONMENT: mode}
    out = subprocess.run(
        [sys.executable, "-c", FIRST], env=env, check=True, capture_output=True, text=True
    ).stdout.split()
    return float(out[0]), float(out[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=10_000)
    parser.add_argument("--releases", type=int, default=24)
    args = parser.parse_args()
    if not kernels.enabled(np.float32):
        raise SystemExit("the compiled loops are not built (make setup): nothing to compare")
    # first, while this process is small: a child's peak RSS counts its parent's at the fork
    compiled_first, plain = _first(COMPILED), _first(kernels.NUMPY)
    paths = {kernels.NUMPY: _predictor(args.samples), COMPILED: _predictor(args.samples)}
    times: dict[str, list[float]] = {mode: [] for mode in paths}
    identical = True
    for k in range(args.releases + 2):  # the first two warm both paths
        loading = (Loading.LOADED, Loading.EMPTY)[k % 2]
        mass = (68_000.0, 22_000.0)[k % 2]
        stamp = T0 + 100.0 + 60.0 * k
        cut = Release(
            stamp, f"C{k}", k + 1, 1.2, mass, 2, loading, destination_track=str(1 + k % 8)
        )
        envelopes = {}
        for mode, predictor in paths.items():
            os.environ[kernels.ENVIRONMENT] = mode
            start = time.perf_counter()
            envelopes[mode] = predictor.on_release(cut, stamp).envelope
            if k >= 2:
                times[mode].append(time.perf_counter() - start)
        a, b = envelopes[kernels.NUMPY], envelopes[COMPILED]
        identical &= a is not None and b is not None and np.array_equal(a.speed_mps, b.speed_mps)
    os.environ.pop(kernels.ENVIRONMENT)
    median = {mode: statistics.median(t) * 1e3 for mode, t in times.items()}
    print(
        f"{args.releases} releases to the 8 tracks in turn, {args.samples:,} samples, "
        "interleaved in one process (median ms):"
    )
    for mode, value in median.items():
        print(f"  {mode:6} {value:7.1f} ms (p90 {np.percentile(times[mode], 90) * 1e3:.1f})")
    print(
        f"  numpy / compiled: {median[kernels.NUMPY] / median[COMPILED]:.2f}; "
        f"envelopes identical: {identical}"
    )
    print(
        "first envelope of a fresh process (imports included) and its peak RSS: "
        f"numpy {plain[0]:.2f} s, {plain[1]:.0f} MB; compiled {compiled_first[0]:.2f} s, "
        f"{compiled_first[1]:.0f} MB"
    )


if __name__ == "__main__":
    main()
