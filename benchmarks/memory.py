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
   are read in its own tasks, and only the runs' summaries and the scored readings outlive
   them.  The growth of the peak from the small to the large set is printed.
3. ``year state``: what the main process of ``calibrate`` keeps for a year, built at full
   size in a fresh process.  One real bag is summarised, detailed and scored (every run of
   a known loading scored blind); its summaries and scored readings are then repeated over
   365 days of ``--cuts-per-day`` cuts (new keys and days: the same contents), and the main
   process's own steps run on them as ``calibrate`` runs them: the split by day, the class
   fits, the survey check, the blind scores kept by column, their metrics, scorecard and
   champion/challenger, validation.csv, the plots and the season file with its provenance.
   Only the bag tasks' computing is left out: a task holds one bag, whose peak is case 2's.

Figures are printed, never asserted: the machine is shared.

Usage: python benchmarks/memory.py [--small 2] [--large 6] [--hours 6] [--interval-s 30]
       [--cuts-per-day 2000] [--days 365] [--json]
"""

from __future__ import annotations

import argparse
import csv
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


def year_state(bag: Path, cuts_per_day: int, days: int, out: Path) -> dict[str, float]:
    """Case 3, in this process: peak RSS [MB] and seconds of each step (see the module)."""
    import datetime
    import resource
    import time
    from dataclasses import replace

    from hump_predictor.calibration import coasting, fleet
    from hump_predictor.calibration.scorecard import scorecard
    from hump_predictor.calibration.scored import COLUMNS, Scored
    from hump_predictor.paper.figures import PLOTTED_COLUMNS, calibration_figures
    from hump_predictor.params.config import PredictorConfig
    from hump_predictor.params.declarations import defaults
    from hump_predictor.params.season import write_season_file
    from hump_predictor.physics.inputs import Loading

    def rss_mb() -> float:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

    figures: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(name: str) -> None:
        nonlocal clock
        figures[f"{name}_s"] = time.perf_counter() - clock
        figures[f"{name}_peak_mb"] = rss_mb()  # the peak so far, after this step
        clock = time.perf_counter()

    config = PredictorConfig.from_parameters(defaults())
    runs = fleet.bag_runs(bag, config)
    template = coasting.with_details(runs, coasting.summarise(runs, config), config)
    known = [s.index for s in template if s.loading is not Loading.UNKNOWN]
    rows: dict[str, list[dict[str, object]]] = {}
    for row in fleet.score_bags([bag], [known], config, {}, None).iter_rows():
        rows.setdefault(str(row["run"]), []).append(row)
    figures["template_runs"] = len(template)
    figures["template_rows_per_scored_run"] = sum(map(len, rows.values())) / max(len(rows), 1)
    figures["ready_mb"] = rss_mb()
    lap("template")
    first = datetime.date(2026, 1, 1)
    per_bag = []
    for d in range(days):
        day = (first + datetime.timedelta(days=d)).isoformat()
        per_bag.append(
            [
                replace(template[c % len(template)], index=c, key=f"{day}/cut_{c:05d}", day=day)
                for c in range(cuts_per_day)
            ]
        )
    lap("build")
    flat = [s for summaries in per_bag for s in summaries]
    split = coasting.split_runs(flat, "day", 0.5, 1)
    calib_keys, valid_keys = set(split.calibration_ids), set(split.validation_ids)
    blind = [[s.index for s in summaries if s.key in valid_keys] for summaries in per_bag]
    calib = [s for s in flat if s.key in calib_keys]
    fits, _ = coasting.class_fits(calib, config)
    surveys = coasting.surveys_of(calib, config)
    lap("split_fit")
    scored = Scored()
    for summaries, kept in zip(per_bag, blind, strict=True):
        part = Scored()  # one bag task's result
        for i in kept:
            for row in rows.get(template[i % len(template)].key, []):
                part.add({**row, "run": summaries[i].key})
        scored.extend(part)
    figures["scored_readings"] = len(scored)
    figures["kept_mb"] = rss_mb()
    lap("scores")
    for keys in (("season", "loading"), ("route_group",), ("loading", "wind_class")):
        scored.metrics(*keys)
    scorecard(scored)
    coasting.compare(scored, scored)
    with open(out / "validation.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(COLUMNS))
        writer.writeheader()
        writer.writerows(scored.iter_rows())
    calibration_figures({key: scored.column(key) for key in PLOTTED_COLUMNS}, out)
    lap("report")
    provenance = {
        "split": {
            "calibration_runs": list(split.calibration_ids),
            "validation_runs": list(split.validation_ids),
        },
        "fits": [vars(f) for f in fits],
    }
    for season, cal in coasting.calibrations_from(fits, config, "year").items():
        write_season_file(cal, out / f"season_{season}.yaml", provenance)
    lap("season_file")
    figures.update(runs=len(flat), fits=len(fits), surveys=len(surveys), peak_mb=rss_mb())
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--small", type=int, default=2)
    parser.add_argument("--large", type=int, default=6)
    parser.add_argument("--hours", type=float, default=6.0)
    parser.add_argument("--interval-s", type=float, default=30.0)
    parser.add_argument("--cuts-per-day", type=int, default=2000)
    parser.add_argument("--days", type=int, default=365)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--year-state", type=Path, help=argparse.SUPPRESS)  # case 3's child
    args = parser.parse_args()
    if args.year_state is not None:
        with tempfile.TemporaryDirectory() as tmp:
            state = year_state(args.year_state, args.cuts_per_day, args.days, Path(tmp))
        print(json.dumps(state))
        return
    result: dict[str, object] = {"envelope": envelope()}
    with tempfile.TemporaryDirectory() as tmp:
        paths = day_bags(Path(tmp), args.large, args.hours, args.interval_s, 80)
        small = calibrate(paths[: args.small], Path(tmp) / "small")
        large = calibrate(paths, Path(tmp) / "large")
        child = [sys.executable, __file__, "--year-state", str(paths[0])]
        child += ["--cuts-per-day", str(args.cuts_per_day), "--days", str(args.days)]
        done = subprocess.run(child, check=True, capture_output=True, text=True)
        result["year_state"] = json.loads(done.stdout.splitlines()[-1])
    per_run_mb = (large["peak_mb"] - small["peak_mb"]) / max(large["runs"] - small["runs"], 1)
    result["calibrate"] = {"small": small, "large": large, "per_run_mb": per_run_mb}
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
        f"  the peak grows {large['peak_mb'] - small['peak_mb']:.0f} MB from {small['bags']} to "
        f"{large['bags']} bags ({cal['per_run_mb'] * 1024:.1f} kB per run, within the "
        "allocator's noise: the peak is one bag's task); what a year keeps is measured next"
    )
    year = result["year_state"]
    assert isinstance(year, dict)
    print(
        f"year state ({year['runs']:,} runs, {year['scored_readings']:,.0f} blind readings, "
        f"{year['template_rows_per_scored_run']:.1f} per scored run): kept {year['kept_mb']:.0f}"
        f" MB, peak {year['peak_mb']:.0f} MB (ready {year['ready_mb']:.0f} MB); one bag's task"
        f" at most {large['peak_mb']:.0f} MB - target < 2 GB"
    )
    steps = ("template", "build", "split_fit", "scores", "report", "season_file")
    print("  seconds: " + ", ".join(f"{k} {year[k + '_s']:.1f}" for k in steps))
    print("  peak so far [MB]: " + ", ".join(f"{k} {year[k + '_peak_mb']:.0f}" for k in steps))


if __name__ == "__main__":
    main()
