"""Calibration speed: per-cut identification, the fleet on 2 Dask workers, and memory.

Prints, side by side in one run (figures are printed, never asserted: the machine is shared):

1. **Identification** of f_eq on the cuts of generated busy days (default yard, one release
   every ``--interval-s`` s): ``calibration.identification.fit_cuts`` (every cut of a route
   one ensemble: an estimate, then a window of candidates around it) against the reference,
   each cut on its own with every candidate of ``F_GRID_PERMILLE`` rolled (397 samples a
   cut: the identification before), timed on ``--reference-cuts`` of the same cuts and
   scaled per cut.  Both in cuts/s of wall and of CPU time, the largest f_eq difference
   between them, and the time a year of one busy hump (730,000 cuts) takes at the measured
   rate (scaled linearly: the work is per route and cut, and a route's ensemble is capped
   at ``CUTS_PER_ENSEMBLE`` cuts).
2. **Fleet**: ``calibrate``'s per-bag task (:func:`calibration.fleet.summarise_bag`: read,
   group into runs, identify) over ``--bags`` bags in this process and on a LocalCluster of 2
   worker processes, wall times and speed-up, and whether the results are identical.
3. **Memory**: peak RSS of ``hump-predictor calibrate`` over those bags, in a fresh process.

Usage: python benchmarks/calibration_speed.py [--bags 4] [--hours 3] [--interval-s 20]
       [--reference-cuts 60] [--json]
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from hump_predictor.calibration import coasting, fleet, identification
from hump_predictor.calibration.identification import F_GRID_PERMILLE, Cut
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.dynamics import integrate_distance
from hump_predictor.physics.inputs import SampleSet
from hump_predictor.synthetic.days import synth_bag

YEAR_CUTS = 730_000  # one busy hump: about 2,000 cuts a day


def reference_fit(cut: Cut, config: PredictorConfig) -> float:
    """One cut on its own, every candidate rolled (the identification before) [permille]."""
    profile, columns = identification.with_points(cut.route.profile(), cut.chainage_m)
    caps = identification.caps_for(profile, cut.route, config)
    vehicle, r = config.vehicle, cut.release
    samples = SampleSet(
        release_speed_mps=r.speed_mps,
        mass_kg=r.mass_kg,
        kappa=vehicle.kappa,
        frontal_area_m2=vehicle.frontal_area_m2
        if math.isnan(r.frontal_area_m2)
        else r.frontal_area_m2,
        drag_coefficient=vehicle.drag_coefficient
        if math.isnan(r.drag_coefficient)
        else r.drag_coefficient,
        resistance_permille=F_GRID_PERMILLE,
        gradient_offset_permille=0.0,
        wind_mps=cut.wind_mps,
        air_density_kgpm3=config.physics.air_density_kgpm3,
    )
    speeds = integrate_distance(
        profile,
        samples,
        gravity_mps2=config.physics.gravity_mps2,
        step_m=config.ensemble.step_m,
        speed_caps_mps=caps,
    ).speed_mps[:, columns]
    sse = np.where(np.isfinite(speeds), (speeds - np.array(cut.speed_mps)) ** 2, 1e6).sum(1)
    best = int(np.argmin(sse))
    if best in (0, F_GRID_PERMILLE.size - 1):
        return math.nan
    y0, y1, y2 = sse[best - 1 : best + 2]
    shift = 0.0
    if y0 - 2 * y1 + y2 > 0:
        shift = 0.5 * (F_GRID_PERMILLE[1] - F_GRID_PERMILLE[0]) * (y0 - y2) / (y0 - 2 * y1 + y2)
    return float(F_GRID_PERMILLE[best] + shift)


def _timed(func: Any) -> tuple[float, float, Any]:
    wall, cpu = time.perf_counter(), time.process_time()
    out = func()
    return time.perf_counter() - wall, time.process_time() - cpu, out


def day_bags(root: Path, bags: int, hours: float, interval_s: float, seed: int) -> list[Path]:
    """``bags`` one-day summer bags of the synthetic yard under ``root``, ``hours`` recorded
    each, one release every ``interval_s`` [s]; day i seeded ``seed + i``."""
    paths = []
    for i in range(bags):
        path = root / f"day_{i}"
        synth_bag(
            path,
            days=1,
            seasons=["summer"],
            seed=seed + i,
            duration_s=hours * 3600.0,
            start_s=1_780_000_000.0 + i * 86_400.0,
            release_interval_s=interval_s,
        )
        paths.append(path)
    return paths


def run(bags: int, hours: float, interval_s: float, reference_cuts: int) -> dict[str, Any]:
    config = PredictorConfig.from_parameters(defaults())
    out: dict[str, Any] = {"bags": bags, "hours_per_bag": hours, "release_interval_s": interval_s}
    with tempfile.TemporaryDirectory() as tmp:
        paths = day_bags(Path(tmp), bags, hours, interval_s, 60)
        # 1. identification, batched against the reference, on the first bag's cuts
        runs = coasting.runs_from_events(fleet.bag_events(paths[0]), config)
        routes = {t: config.yard.route(t) for t in config.yard.tracks}
        cuts = [
            coasting._cut(routes[r.track], r, coasting._usable(routes[r.track], r.measurements))
            for r in runs
            if r.track in routes
        ]
        wall, cpu, (f_hat, _) = _timed(lambda: identification.fit_cuts(cuts, config))
        sample = cuts[:: max(1, len(cuts) // reference_cuts)][:reference_cuts]
        index = [cuts.index(c) for c in sample]
        ref_wall, ref_cpu, f_ref = _timed(lambda: [reference_fit(c, config) for c in sample])
        f_ref = np.array(f_ref)
        both = np.isfinite(f_ref) & np.isfinite(f_hat[index])
        out["identification"] = {
            "cuts": len(cuts),
            "batched_cuts_per_s_wall": len(cuts) / wall,
            "batched_cuts_per_s_cpu": len(cuts) / cpu,
            "reference_cuts": len(sample),
            "reference_cuts_per_s_wall": len(sample) / ref_wall,
            "reference_cuts_per_s_cpu": len(sample) / ref_cpu,
            "speedup_cpu": (len(cuts) / cpu) / (len(sample) / ref_cpu),
            "max_f_difference_permille": float(np.max(np.abs(f_hat[index][both] - f_ref[both]))),
            "same_unidentified": bool((np.isnan(f_ref) == np.isnan(f_hat[index])).all()),
            "year_minutes_at_cpu_rate": YEAR_CUTS / (len(cuts) / cpu) / 60.0,
        }
        # 2. the fleet: per-bag tasks here and on 2 local workers
        task = functools.partial(fleet.summarise_bag, config=config)
        here_s, _, here = _timed(lambda: fleet.map_bags(task, paths, None))
        with fleet.cluster(None, 2) as client:
            fleet.map_bags(task, paths[:1], client)  # warm the workers (imports)
            there_s, _, there = _timed(lambda: fleet.map_bags(task, paths, client))
        same = repr(here) == repr(there)  # repr: NaN fields compare
        total = sum(len(summaries) for summaries in here)
        out["fleet"] = {
            "runs": total,
            "one_process_s": here_s,
            "two_workers_s": there_s,
            "speedup": here_s / there_s,
            "identical": same,
        }
        # 3. peak RSS of calibrate over the bags, in a fresh process
        code = (
            "import resource, sys\n"
            "from hump_predictor.cli.main import main\n"
            "code = main(sys.argv[1:])\n"
            "print('RSS', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
        )
        args = ["calibrate", *map(str, paths), "--season", "summer", "--out", f"{tmp}/cal"]
        done = subprocess.run(
            [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=3600
        )
        rss = [line for line in done.stdout.splitlines() if line.startswith("RSS")]
        out["calibrate_peak_rss_mb"] = int(rss[-1].split()[1]) / 1024 if rss else math.nan
        out["calibrate_returncode"] = done.returncode
    out["this_process_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def text(data: dict[str, Any]) -> str:
    i, f = data["identification"], data["fleet"]
    return "\n".join(
        [
            f"identification of {i['cuts']} cuts (one generated day of "
            f"{data['hours_per_bag']:g} h, a release every {data['release_interval_s']:g} s):",
            f"  batched (fit_cuts)         {i['batched_cuts_per_s_cpu']:8.0f} cuts/s CPU "
            f"{i['batched_cuts_per_s_wall']:8.0f} cuts/s wall",
            f"  reference (397 per cut)    {i['reference_cuts_per_s_cpu']:8.0f} cuts/s CPU "
            f"{i['reference_cuts_per_s_wall']:8.0f} cuts/s wall "
            f"(on {i['reference_cuts']} of the cuts, scaled per cut)",
            f"  speed-up {i['speedup_cpu']:.1f}x (CPU); f_eq within "
            f"{i['max_f_difference_permille']:.1e} permille of the reference, same cuts "
            f"unidentified: {i['same_unidentified']}",
            f"  a year of one hump ({YEAR_CUTS:,} cuts) at that rate: "
            f"{i['year_minutes_at_cpu_rate']:.1f} min of CPU in one process (scaled linearly)",
            f"fleet: calibrate's per-bag identification of {data['bags']} bags "
            f"({f['runs']} runs):",
            f"  one process {f['one_process_s']:.2f} s, LocalCluster of 2 workers "
            f"{f['two_workers_s']:.2f} s: speed-up {f['speedup']:.2f}x, identical: "
            f"{f['identical']}",
            f"calibrate over the {data['bags']} bags: peak RSS "
            f"{data['calibrate_peak_rss_mb']:.0f} MB (exit {data['calibrate_returncode']})",
        ]
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--bags", type=int, default=4)
    parser.add_argument("--hours", type=float, default=3.0)
    parser.add_argument("--interval-s", type=float, default=20.0)
    parser.add_argument("--reference-cuts", type=int, default=60)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    data = run(args.bags, args.hours, args.interval_s, args.reference_cuts)
    print(json.dumps(data, indent=2) if args.json else text(data))


if __name__ == "__main__":
    main()
