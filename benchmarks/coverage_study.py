"""Blind P5-P95 coverage per detector, constant wind vs wind process, at release and updated.

Synthesises blind yard days (``hump_predictor.synthetic.days.synth_days``: the default yard, a
wind regime per day, wind that varies during each roll) and replays them through a
:class:`~hump_predictor.service.predictor.Predictor` as the node sees them.  Each reading of a
detector (and of the coupling point) is scored twice: against the cut's release-time envelope,
and against the envelope updated from the cut's previous reading (the last update before it).
A reading is inside when it falls in the reading's P5-P95 band
(:func:`~hump_predictor.service.predictor.reading_band_mps`: the speed's band widened by the
detector's error).  Printed per detector (its role and chainages): readings, coverage, the
mean CRPS of the release-time ensemble against the reading, and the mean P5-P95 width of
the speed (the coupling point also for the cuts whose predicted coupling
point was right within ``FILL_KNOWN_M``), side by side for the ensembles of ``CONFIGURATIONS``
on the same days: ``constant`` (each sample's wind constant over the roll,
``wind.process_window_s`` 0) and ``process`` (the default: the wind an Ornstein-Uhlenbeck
process in time around each sample's constant part, fitted to the anemometer's last
``wind.process_window_s``).  ``--set`` (parameter=value, repeatable) applies to both.

The yard's retarders are told to the predictor as the generator has them (``TRUTH_RETARDERS``:
the fixed exit speeds, exactly).  The calibration is the hidden truth's own class law (the
default; ``--no-oracle``: the default calibration): the per-cut f_eq mean and spread of each
loading state measured on separate calibration days of the same generator, so that the
figures judge the ensemble's other uncertainties and the update, not the calibration
(``hump-predictor calibrate`` is scored separately).

Also the release-time PIT histogram (every reading, and the detectors without the coupling
point) with its chi-square and KS p-values.

Usage: python benchmarks/coverage_study.py [--days 4] [--seed 101] [--samples 4000]
       [--set ensemble.gradient_sigma_permille=0] [--only process] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import re
import time
from collections import defaultdict

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.service.envelope import Envelope
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor, reading_band_mps
from hump_predictor.synthetic.days import SynthDays, synth_days
from hump_predictor.uncertainty.scoring import uniformity

COUPLING_POINT = "coupling_point"
# The coupling point's row is also given for the cuts whose predicted coupling point was
# within this of the true one [m]: the track's fill, not the wind, decides the others.
FILL_KNOWN_M = 20.0
CALIBRATION_SEED = 9_000  # the calibration days' seed: never one of the blind days'
# The synthetic yard's retarders bring a faster cut to the fixed exit speed of its braking
# position, exactly and whatever the energy: the predictor is told so.
TRUTH_RETARDERS: dict[str, object] = {
    "decision.advice_policy": "fixed",
    "decision.retarder_control_sigma_mps": [0.0, 0.0, 0.0],
    "decision.retarder_energy_capacity_j": [1e8, 1e8, 1e8],
}
# The ensembles compared, on the same days: name -> their settings.
CONFIGURATIONS: dict[str, dict[str, object]] = {
    "constant": {"wind.process_window_s": 0.0},
    "process": {},
}


def oracle_calibration(days: int, season: str) -> dict[str, float]:
    """Per-cut f_eq mean and std [permille] of each true loading on calibration days."""
    truth = synth_days(days=days, seasons=(season,), seed=CALIBRATION_SEED).truth
    values: dict[str, float] = {}
    for label in ("empty", "loaded"):
        f = np.array([t["resistance_permille"] for t in truth if t["true_loading"] == label])
        values[f"calibration.{season}.{label}_resistance_mean_permille"] = float(f.mean())
        values[f"calibration.{season}.{label}_resistance_std_permille"] = float(f.std(ddof=1))
    return values


def role(detector_id: str) -> str:
    """A detector's role: a group or track radar's id without its route's suffix."""
    return re.sub(r"^((group|group_exit|track|track_exit)_radar)_\w+$", r"\1", detector_id)


def band(env: Envelope, chainage_m: float, sigma_mps: float) -> tuple[float, float, float]:
    """The reading's P5 and P95 at ``chainage_m`` and the speed's P5-P95 width [m/s]."""
    p05, p50, p95 = (
        float(np.interp(chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
    )
    low, high = reading_band_mps(p05, p50, p95, sigma_mps)
    return low, high, p95 - p05


def run(synth: SynthDays, samples: int, settings: dict[str, object], oracle: bool) -> dict:
    """Replay ``synth`` through a predictor of ``settings``; coverage and width per detector."""
    values = {**defaults(), "ensemble.samples": samples, **TRUTH_RETARDERS}
    if oracle:
        values.update(oracle_calibration(3, "summer"))
    values.update(settings)
    config = PredictorConfig.from_parameters(values)
    predictor = Predictor(config, synth.events[0].stamp_s)
    sigma = config.update.detector_sigma_mps
    rows: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    latest: dict[str, Envelope] = {}
    first: dict[str, Envelope] = {}
    t0 = time.perf_counter()
    for event in synth.events:
        if isinstance(event, WindSample):
            predictor.on_wind(event, event.stamp_s)
        elif isinstance(event, Occupancy):
            predictor.on_occupancy(event, event.stamp_s)
        elif isinstance(event, Release):
            envelope = predictor.on_release(event, event.stamp_s).envelope
            if envelope is not None:  # a re-route's envelope replaces the first
                first[event.cut_id] = envelope
        elif isinstance(event, Measurement):
            before = latest.get(event.cut_id)
            released = first.get(event.cut_id)
            outcome = predictor.on_measurement(event, event.stamp_s)
            if outcome.rejected or released is None:
                continue
            names = [role(event.detector_id)]
            if event.detector_id == COUPLING_POINT and (
                abs(event.chainage_m - released.coupling_chainage_m) <= FILL_KNOWN_M
            ):
                names.append(f"{COUPLING_POINT}|fill_ok")
            for name in names:
                row = rows[name]
                row["chainage_m"].append(event.chainage_m)
                row["inside"].append(float(outcome.inside))
                row["pit"].append(outcome.pit)
                row["crps_mps"].append(outcome.crps_mps)
                row["width_mps"].append(outcome.predicted_mps[2] - outcome.predicted_mps[0])
                if before is not None:
                    low, high, width = band(before, event.chainage_m, sigma)
                    row["updated_inside"].append(float(low <= event.speed_mps <= high))
                    row["updated_width_mps"].append(width)
            if outcome.updated is not None:
                latest[event.cut_id] = outcome.updated
    elapsed = time.perf_counter() - t0
    table = {}
    for name, row in rows.items():
        table[name] = {
            "chainage_m": f"{min(row['chainage_m']):.0f}-{max(row['chainage_m']):.0f}",
            "first_m": min(row["chainage_m"]) + (1.0 if "|" in name else 0.0),
            "n": len(row["inside"]),
            "coverage": float(np.mean(row["inside"])),
            "width_mps": float(np.mean(row["width_mps"])),
            "crps_mps": float(np.nanmean(row["crps_mps"])),
            "n_updated": len(row["updated_inside"]),
            "updated_coverage": (
                float(np.mean(row["updated_inside"])) if row["updated_inside"] else math.nan
            ),
            "updated_width_mps": (
                float(np.mean(row["updated_width_mps"])) if row["updated_inside"] else math.nan
            ),
        }
    every = [x for k, r in rows.items() if "|" not in k for x in r["inside"]]
    pit_all = uniformity(np.array([x for k, r in rows.items() if "|" not in k for x in r["pit"]]))
    pit_detectors = uniformity(
        np.array(
            [x for k, r in rows.items() if k != COUPLING_POINT and "|" not in k for x in r["pit"]]
        )
    )
    updated = [x for k, r in rows.items() if "|" not in k for x in r["updated_inside"]]
    crps = [x for k, r in rows.items() if "|" not in k for x in r["crps_mps"]]
    return {
        "settings": settings,
        "samples": samples,
        "elapsed_s": elapsed,
        "n": len(every),
        "coverage": float(np.mean(every)),
        "crps_mps": float(np.nanmean(crps)),
        "n_updated": len(updated),
        "updated_coverage": float(np.mean(updated)) if updated else math.nan,
        "pit": {
            name: {
                "n": u.n,
                "chi2_p": u.p_value,
                "ks_p": u.ks_p_value,
                "density": [round(float(d), 3) for d in u.density],
            }
            for name, u in (("all", pit_all), ("detectors", pit_detectors))
        },
        "by_detector": table,
    }


def _value(text: str) -> object:
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--days", type=int, default=4)
    parser.add_argument("--seed", type=int, default=101)
    parser.add_argument("--samples", type=int, default=4000)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--only", choices=sorted(CONFIGURATIONS), action="append")
    parser.add_argument("--no-oracle", action="store_true", help="the default calibration")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    settings = {k: _value(v) for k, v in (s.split("=", 1) for s in args.set)}
    synth = synth_days(days=args.days, seasons=("summer",), seed=args.seed)
    names = args.only or list(CONFIGURATIONS)
    results = {
        name: run(synth, args.samples, {**CONFIGURATIONS[name], **settings}, not args.no_oracle)
        for name in names
    }
    if args.json:
        print(json.dumps({"days": args.days, "seed": args.seed, "results": results}, indent=1))
        return
    print(
        f"settings {settings or 'defaults'}; {args.days} blind days, seed {args.seed}, "
        f"{args.samples} samples ("
        + ", ".join(f"{n} {r['elapsed_s']:.0f} s" for n, r in results.items())
        + ")"
    )
    for name, r in results.items():
        print(
            f"overall {name:9}: release-time {r['coverage']:.1%} of {r['n']} "
            f"(CRPS {r['crps_mps']:.4f} m/s), updated {r['updated_coverage']:.1%} of "
            f"{r['n_updated']}"
        )
        for scope, u in r["pit"].items():
            print(
                f"  release-time PIT ({scope}): {u['n']} readings, chi2 p = {u['chi2_p']:.2g}, "
                f"KS p = {u['ks_p']:.2g}; density per tenth "
                + " ".join(f"{d:.2f}" for d in u["density"])
            )
    print(
        "P5-P95 coverage [%], mean P5-P95 speed width [m/s] and (release time) mean CRPS [m/s] "
        "per detector: at release time (rel) and updated from the cut's previous reading (upd)"
    )
    head = "".join(f" {'rel ' + n[:5]:>9} {'width':>5} {'crps':>6}" for n in names)
    head += "".join(f" {'upd ' + n[:5]:>9} {'width':>5}" for n in names)
    print(f"{'detector':22} {'chainage':>9} {'n':>5} {'n_upd':>5}" + head)
    reference = results[names[-1]]["by_detector"]
    order = sorted(reference, key=lambda key: reference[key]["first_m"])
    for key in order:
        rows = [results[n]["by_detector"][key] for n in names]
        line = f"{key:22} {rows[0]['chainage_m']:>9} {rows[0]['n']:5d} {rows[0]['n_updated']:5d}"
        line += "".join(
            f" {r['coverage'] * 100:9.1f} {r['width_mps']:5.2f} {r['crps_mps']:6.3f}" for r in rows
        )
        line += "".join(
            f" {r['updated_coverage'] * 100:9.1f} {r['updated_width_mps']:5.2f}" for r in rows
        )
        print(line)


if __name__ == "__main__":
    main()
