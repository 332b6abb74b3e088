"""Latency and load of hump_predictor_node over DDS on loopback; prints figures.

Starts the node in its own process on the default yard (10,000 samples; the releases go to
each of its 8 tracks in turn, routes of 13 report chainages and 980-1,180 m), then measures,
from a second process:

- latency: release published -> its envelope received, one release at a time;
- sustained load: releases at a fixed rate, every one answered, latency over time;
- burst: many releases within one second, every one answered (no silent loss);
- the node's peak resident memory (VmHWM).

Figures are printed, never asserted: the machines are shared and noisy.
Usage: python benchmarks/node_load.py [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import operator
import os
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np
import rclpy

from hump_predictor.interface import to_message
from hump_predictor.ros.client import NodeProcess
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.security.endpoints import SIGNING_KEY_ENV, TRUSTED_KEYS_ENV
from hump_predictor.service.events import WindSample

# The release probe is a test helper; the benchmarks run from the source checkout.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
from helpers.keys import session_keyring
from helpers.params import write_params
from helpers.probe import ReleaseProbe


def peak_rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def summary(values: np.ndarray) -> dict:
    if values.size == 0:
        return {"n": 0}
    return {
        "n": int(values.size),
        "p50_ms": float(np.percentile(values, 50)),
        "p99_ms": float(np.percentile(values, 99)),
        "max_ms": float(values.max()),
    }


def run(quick: bool) -> dict:
    # the declared defaults (config/hump_predictor.yaml) with the key files of a test session:
    # the node requires authenticated releases, and the probe signs as the yard
    keyring = session_keyring()
    os.environ[SIGNING_KEY_ENV] = str(keyring.yard_key)
    os.environ[TRUSTED_KEYS_ENV] = str(keyring.trusted)
    params = write_params(Path(tempfile.mkdtemp(prefix="node_load_")) / "params.yaml", {})
    rclpy.init()
    node = NodeProcess(params)
    probe = ReleaseProbe("load_probe")
    client = probe.client
    out: dict = {"samples": 10_000, "routes": "the default yard's 8 tracks in turn"}
    try:
        client.wait_for_node()
        start = time.time() - 30
        for i in range(30):  # a measured wind, so the envelope is the normal one
            client.wind_pub.publish(
                to_message(WindSample(start + i, "a", 4.0, 30.0, 7.0), MESSAGES)
            )
        client.spin_for(1.0)
        # 1. latency, one at a time
        cuts = []
        for _ in range(30 if quick else 200):
            cuts.append(probe.release())
            client.spin_until(partial(operator.contains, probe.got, cuts[-1]), 5.0)
            client.spin_for(0.02)
        out["latency"] = summary(probe.latencies_ms(cuts))
        # 2. sustained rate
        rate, seconds = 10.0, (10.0 if quick else 60.0)
        cuts = []
        t0 = time.perf_counter()
        invalid = 0
        for k in range(int(rate * seconds)):
            while time.perf_counter() < t0 + k / rate:
                client.executor.spin_once(timeout_sec=0.002)
            if k % 20 == 19:  # one in twenty is invalid: counted, never answered
                probe.release(valid=False)
                invalid += 1
                continue
            cuts.append(probe.release())
        client.spin_until(lambda: all(c in probe.got for c in cuts), 30.0)
        lat = probe.latencies_ms(cuts)
        tail = lat[-max(1, len(lat) // 10) :]
        out["sustained"] = {
            "rate_per_s": rate,
            "seconds": seconds,
            "sent": len(cuts) + invalid,
            "invalid": invalid,
            "answered": int(sum(c in probe.got for c in cuts)),
            **summary(lat),
            "last_10pct_p50_ms": float(np.percentile(tail, 50)) if len(tail) else None,
        }
        # 3. burst
        burst = 60
        cuts = []
        t0 = time.perf_counter()
        for k in range(burst):
            # paced by waiting on the probe's executor, which takes each envelope as it comes
            # (its receive time is the one measured); not by spinning a core the node needs
            while (wait := t0 + k / burst - time.perf_counter()) > 0:
                client.executor.spin_once(timeout_sec=min(wait, 0.002))
            if k % 10 == 9:
                probe.release(valid=False)
                invalid += 1
                continue
            cuts.append(probe.release())
        sent_over_s = time.perf_counter() - t0
        client.spin_until(lambda: all(c in probe.got for c in cuts), 30.0)
        out["burst"] = {
            "sent": burst,
            "within_s": 1.0,
            "sent_over_s": sent_over_s,
            "invalid": burst - len(cuts),
            "answered": int(sum(c in probe.got for c in cuts)),
            **summary(probe.latencies_ms(cuts)),
        }
        client.spin_for(1.5)  # the next diagnostics count everything
        counts = client.diagnostic_values().get("hump_predictor: releases", {})
        out["releases_received"] = int(counts.get("releases_received", 0))
        out["releases_sent"] = probe.sequence
        out["rejections_counted"] = int(counts.get("release_rejected.bad_mass", 0))
        out["invalid_sent"] = invalid
        out["envelopes_counted"] = int(counts.get("envelopes", 0))
        out["envelopes_received"] = sum(len(t) for t in probe.got.values())
        out["duplicated_envelopes"] = probe.duplicates
        out["guard_failures_received"] = len(probe.guard_problems)
        out["node_peak_rss_mb"] = peak_rss_mb(node.proc.pid)
    finally:
        client.close()
        node.stop()
        rclpy.try_shutdown()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="10 s sustained, 30 latency runs")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    data = run(args.quick)
    if args.json:
        print(json.dumps(data, indent=2))
        return
    lat, sus, bur = data["latency"], data["sustained"], data["burst"]
    print(f"node: {data['samples']} samples, {data['routes']}, DDS on loopback")
    print(
        f"latency release->envelope: p50 {lat['p50_ms']:.1f} ms, p99 {lat['p99_ms']:.1f} ms "
        f"(n={lat['n']})"
    )
    print(
        f"sustained {sus['rate_per_s']:.0f}/s for {sus['seconds']:.0f} s: "
        f"{sus['answered']}/{sus['sent'] - sus['invalid']} valid answered "
        f"({sus['invalid']} invalid), p50 {sus['p50_ms']:.1f} ms, "
        f"p99 {sus['p99_ms']:.1f} ms, last 10 % p50 {sus['last_10pct_p50_ms']:.1f} ms"
    )
    print(
        f"burst {bur['sent']} in {bur['within_s']:.0f} s (sent over {bur['sent_over_s']:.2f} s, "
        "envelopes taken as they come): "
        f"{bur['answered']}/"
        f"{bur['sent'] - bur['invalid']} valid answered ({bur['invalid']} invalid), "
        f"p50 {bur['p50_ms']:.0f} ms, max {bur['max_ms']:.0f} ms"
    )
    lost = data["releases_sent"] - data["envelopes_received"] - data["rejections_counted"]
    print(
        f"every release: {data['releases_received']}/{data['releases_sent']} received by the "
        f"node, {data['envelopes_received']} envelopes ({data['envelopes_counted']} counted), "
        f"{data['rejections_counted']}/{data['invalid_sent']} invalid counted as rejected; "
        f"silent losses {lost}"
    )
    print(
        f"duplicated envelopes: {data['duplicated_envelopes']}; envelopes failing the guard: "
        f"{data['guard_failures_received']}; node peak RSS "
        f"{data['node_peak_rss_mb']:.0f} MB"
    )


if __name__ == "__main__":
    main()
