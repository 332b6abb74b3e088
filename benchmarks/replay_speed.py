"""Offline replay speed: one recorded hour through the predictor; prints figures.

Synthesises a one-hour recorded day (``hump_predictor.synthetic.days.synth_bag``, default yard, one
release every 20 s on average, wind at 1 Hz, four detectors) into a temporary directory,
replays it offline (``hump_predictor.bags.replay.replay_offline``) with the default parameters
(10,000 samples per ensemble), and prints the wall time, the recorded span and the speed-up
over real time (target: at least 100x).  When the default parameters update envelopes from
measurements (``update.enabled``), the replay without those updates is timed too, since
they re-run an ensemble per measured speed.  Figures are printed, never asserted: the machines
are shared and noisy.

Usage: python benchmarks/replay_speed.py [--duration-s 3600] [--samples 10000] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from hump_predictor.bags.reader import bag_info, read_bag
from hump_predictor.bags.replay import load_config, replay_offline, replay_records
from hump_predictor.params.declarations import defaults
from hump_predictor.synthetic.days import synth_bag

TARGET_SPEEDUP = 100.0


def run(duration_s: float, samples: int) -> dict:
    values = defaults()
    values["ensemble.samples"] = samples
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "hour"
        t0 = time.perf_counter()
        synth = synth_bag(bag, duration_s=duration_s, seed=7)
        synth_s = time.perf_counter() - t0
        size = sum(f.stat().st_size for f in bag.iterdir())
        info = bag_info(bag)
        t0 = time.perf_counter()
        records = read_bag(bag)
        read_s = time.perf_counter() - t0
        t0, c0 = time.perf_counter(), time.process_time()
        result = replay_offline(
            bag, values, out_bag=Path(tmp) / "envelopes", csv_path=Path(tmp) / "envelopes.csv"
        )
        total_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    span_s = result.span_s
    data = {
        "samples": samples,
        "recorded_span_s": span_s,
        "messages": info.message_count,
        "bag_bytes": size,
        "releases": synth.releases,
        "measurements": synth.measurements,
        "wind": synth.wind,
        "envelopes": len(result.envelopes),
        "envelopes_at_release": len(result.release_envelopes),
        "synth_wall_s": synth_s,
        "read_bag_wall_s": read_s,
        "replay_wall_s": result.wall_s,
        "replay_with_io_wall_s": total_s,
        "replay_with_io_cpu_s": cpu_s,
        "speedup": span_s / result.wall_s,
        "speedup_with_io": span_s / total_s,
        "speedup_cpu": span_s / cpu_s,
        "ms_per_envelope": 1e3 * result.wall_s / max(len(result.envelopes), 1),
        "cpus": os.cpu_count(),
        "load_average_1min": os.getloadavg()[0],
    }
    if values.get("update.enabled"):  # the online update from measurements is in force
        quiet = load_config({**values, "update.enabled": False})
        c0 = time.process_time()
        releases_only = replay_records(records, quiet)
        data["release_only_wall_s"] = releases_only.wall_s
        data["release_only_cpu_s"] = time.process_time() - c0
        data["release_only_speedup"] = span_s / releases_only.wall_s
    return data


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--duration-s",
        type=float,
        default=3600.0,
        help="span of the releases of the recorded day [s] (default 3600)",
    )
    parser.add_argument(
        "--samples",
        type=int,
        default=10_000,
        help="Monte Carlo samples per ensemble (default 10,000, the default)",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args()
    data = run(args.duration_s, args.samples)
    if args.json:
        print(json.dumps(data, indent=2))
        return
    print(
        f"recorded day: {data['recorded_span_s']:.0f} s, {data['releases']} releases, "
        f"{data['measurements']} measurements, {data['wind']} wind samples "
        f"({data['messages']} messages, {data['bag_bytes'] / 1e3:.0f} kB mcap); "
        f"synthesised in {data['synth_wall_s']:.2f} s"
    )
    print(f"reading the bag: {data['read_bag_wall_s']:.2f} s")
    print(
        f"offline replay, {data['samples']} samples: {data['envelopes']} envelopes "
        f"({data['envelopes_at_release']} at release) in {data['replay_wall_s']:.1f} s "
        f"wall, {data['replay_with_io_cpu_s']:.1f} s CPU ({data['ms_per_envelope']:.0f} ms "
        f"per envelope; {data['cpus']} CPUs, load average {data['load_average_1min']:.1f})"
    )
    verdict = "meets" if data["speedup"] >= TARGET_SPEEDUP else "below"
    print(
        f"speed-up over real time: {data['speedup']:.0f}x wall ({verdict} the "
        f"{TARGET_SPEEDUP:.0f}x target), {data['speedup_cpu']:.0f}x on CPU time; "
        f"with writing the bag and CSV: {data['speedup_with_io']:.0f}x wall"
    )
    if "release_only_speedup" in data:
        print(
            f"without the online update from measurements (update.enabled false): "
            f"{data['release_only_wall_s']:.1f} s wall, {data['release_only_cpu_s']:.1f} s "
            f"CPU, {data['release_only_speedup']:.0f}x"
        )


if __name__ == "__main__":
    main()
