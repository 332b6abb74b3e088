"""Peak memory: a 100,000-sample envelope with advice, and ``calibrate`` as its bags grow.

Each figure is the peak resident set (RSS) of a fresh process, read from ``getrusage``:

1. ``envelope``: a process that imports the service and predicts one release of a loaded cut
   to track 4, the longest route of the default yard (1,180 m, three retarders), with
   ``ensemble.samples`` 100,000 and the advice on (target: below 300 MB).  The import alone
   is printed beside it.
2. ``calibrate``: ``hump-predictor calibrate`` over ``--small`` (at least 2: it splits by
   day) and then ``--large`` one-day
   bags of the synthetic yard (``--hours`` recorded per day, one release every
   ``--interval-s``), in one process each.  calibrate streams its bags: each bag's events
   are read, identified and scored in its own task, and only the runs outlive it.  The
   growth per bag, scaled to a year of one hump (365 bags of ``--cuts-per-day`` cuts, by
   the cuts), is printed against the 2 GB target.  The scaling is linear in the runs kept,
   which is what grows: stated, not measured on a year.

Figures are printed, never asserted: the machine is shared.

Usage: python benchmarks/memory.py [--small 2] [--large 6] [--hours 6] [--interval-s 30]
       [--cuts-per-day 2000] [--json]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from calibration_speed import day_bags  # the benchmarks' directory is on the path

ENVELOPE = """
import math, resource, time
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor
imported = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
T0 = 1_800_000_000.0
p = Predictor(PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 100_000}), T0)
for i in range(60):
    p.on_wind(WindSample(T0 + i, "a", 3.0, 90.0, math.nan), T0 + i)
p.on_occupancy(Occupancy(T0 + 60, "4", 400.0, 10), T0 + 60)
cut = Release(T0 + 61, "C1", 1, 1.2, 68_000.0, 2, Loading.LOADED, destination_track="4")
start = time.perf_counter()
envelope = p.on_release(cut, T0 + 61).envelope
assert envelope is not None and len(envelope.advice.advice_mps) == 3
print(imported, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, time.perf_counter() - start)
"""
# GNU time's verbose report; getrusage of the child gives the same, but only its maximum
PEAK = re.compile(r"Maximum resident set size \(kbytes\): (\d+)")


def envelope() -> dict[str, float]:
    out = subprocess.run(
        [sys.executable, "-c", ENVELOPE], check=True, capture_output=True, text=True
    ).stdout.split()
    imported_kb, peak_kb, seconds = float(out[0]), float(out[1]), float(out[2])
    return {"import_mb": imported_kb / 1024, "peak_mb": peak_kb / 1024, "seconds": seconds}


def calibrate(bags: list[Path], out: Path) -> dict[str, float]:
    """Peak RSS [MB] and the runs of one ``calibrate`` process over ``bags``."""
    done = subprocess.run(
        [
            "/usr/bin/time",
            "-v",
            sys.executable,
            "-m",
            "hump_predictor.cli.main",
            "calibrate",
            *map(str, bags),
            "--out",
            str(out),
        ],
        check=False,
        capture_output=True,
        text=True,
    )
    if done.returncode:
        raise SystemExit(f"calibrate failed ({done.returncode}): {done.stderr[-2000:]}")
    peak = PEAK.search(done.stderr)
    runs = re.search(r"^(\d+) runs:", done.stdout, re.M)
    assert peak is not None and runs is not None, done.stderr[-2000:]
    return {"bags": len(bags), "runs": int(runs.group(1)), "peak_mb": int(peak.group(1)) / 1024}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", type=int, default=2)
    parser.add_argument("--large", type=int, default=6)
    parser.add_argument("--hours", type=float, default=6.0)
    parser.add_argument("--interval-s", type=float, default=30.0)
    parser.add_argument("--cuts-per-day", type=int, default=2000)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    result: dict[str, object] = {"envelope": envelope()}
    with tempfile.TemporaryDirectory() as tmp:
        paths = day_bags(Path(tmp), args.large, args.hours, args.interval_s, 80)
        small = calibrate(paths[: args.small], Path(tmp) / "small")
        large = calibrate(paths, Path(tmp) / "large")
    per_run_mb = (large["peak_mb"] - small["peak_mb"]) / max(large["runs"] - small["runs"], 1)
    year_runs = 365 * args.cuts_per_day
    result["calibrate"] = {
        "small": small,
        "large": large,
        "per_run_mb": per_run_mb,
        "year_runs": year_runs,
        "year_peak_mb_scaled": large["peak_mb"] + per_run_mb * (year_runs - large["runs"]),
    }
    if args.json:
        print(json.dumps(result, indent=1))
        return
    env = result["envelope"]
    cal = result["calibrate"]
    assert isinstance(env, dict) and isinstance(cal, dict)
    print(
        f"100,000-sample envelope with advice, track 4: peak RSS {env['peak_mb']:.0f} MB "
        f"(import {env['import_mb']:.0f} MB; {env['seconds']:.2f} s) - target < 300 MB"
    )
    print(
        f"calibrate: {small['bags']} bags, {small['runs']} runs: peak {small['peak_mb']:.0f} MB; "
        f"{large['bags']} bags, {large['runs']} runs: peak {large['peak_mb']:.0f} MB"
    )
    print(
        f"  {cal['per_run_mb'] * 1024:.1f} kB per run kept; a year of one hump "
        f"({cal['year_runs']:,} runs), scaled: {cal['year_peak_mb_scaled']:.0f} MB "
        "- target < 2 GB"
    )


if __name__ == "__main__":
    main()
