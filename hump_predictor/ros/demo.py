"""``make demo``: the live node on the embedded default yard, fed by a synthetic yard.

Starts hump_predictor_node on its default parameters (config/hump_predictor.yaml
documents them) and a synthetic yard stream (``hump-predictor synth-stream``), each in
its own process, and shows every cut as it is released and predicted, and every detector
reading against its prediction.  Ends after ``--duration-s`` of wall time (or Ctrl-C) with the
node's validation summary, and exits 0.
"""

from __future__ import annotations

import argparse
import math
import signal
import subprocess
import sys
import time
from collections.abc import Sequence

import numpy as np
import rclpy
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement

from hump_predictor.interface import (
    TOPICS,
    envelope_from_msg,
    measurement_from_msg,
    release_from_msg,
)
from hump_predictor.physics.inputs import Loading
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.qos import PROFILES
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Release


def flags(status: Status) -> str:
    """Names of the set status bits, or OK."""
    names = [str(flag.name) for flag in Status if flag and status & flag]
    return ", ".join(names) if names else "OK"


def format_release(release: Release) -> str:
    """One line of release data."""
    loading = release.loading
    label = loading.label if isinstance(loading, Loading) else f"loading_state {loading}"
    return (
        f"{release.cut_id} seq {release.sequence}: {label}, "
        f"{release.mass_kg / 1000:.1f} t, {release.wagon_count} wagon(s), "
        f"released at {release.speed_mps:.2f} m/s"
    )


def format_envelope(env: Envelope) -> list[str]:
    """The envelope as a small table."""
    wind = env.wind_along_track_mps
    label = "tailwind" if wind > 0 else "headwind" if wind < 0 else "calm"
    lines = [
        f"  wind along track {wind:+.1f} m/s ({label}); season {env.season} "
        f"({env.calibration_id}); {env.samples} samples; flags: {flags(env.status)}",
        f"  {'chainage':18} {'[m]':>6}  {'speed P5/P50/P95 [m/s]':>23}  "
        f"{'time P5/P50/P95 [s]':>21}  {'arrive':>6}",
    ]
    for j, name in enumerate(env.chainage_name):
        speed = "/".join(f"{v:.2f}" for v in env.speed_mps[:, j])
        times = "/".join("-" if math.isnan(v) else f"{v:.1f}" for v in env.time_s[:, j])
        lines.append(
            f"  {name:18} {env.chainage_m[j]:6.0f}  {speed:>23}  {times:>21}  "
            f"{env.arrival_probability[j]:6.3f}"
        )
    lines.append(
        f"  P(coupling > {env.coupling_speed_limit_mps:.1f} m/s) = "
        f"{env.coupling_overspeed_probability:.2f}; retarder energy P50/P95 "
        f"{env.retarder_energy_p50_j / 1e3:.0f}/{env.retarder_energy_p95_j / 1e3:.0f} kJ"
        + (
            ""
            if math.isnan(env.catch_up_gap_p05_s)
            else f"; P5 gap to previous cut {env.catch_up_gap_p05_s:.1f} s"
        )
    )
    return lines


class Display:
    """Prints releases, envelopes and measurements as they arrive."""

    def __init__(self, client: YardClient) -> None:
        self.envelopes: dict[str, Envelope] = {}
        self.releases: dict[str, Release] = {}
        self.scored: list[tuple[float, bool]] = []
        node = client.node
        node.create_subscription(
            ReleaseEvent, TOPICS["release"], self._on_release, PROFILES["release"]
        )
        node.create_subscription(
            SpeedMeasurement,
            TOPICS["measured_speed"],
            self._on_measurement,
            PROFILES["measured_speed"],
        )
        self.client = client

    def _on_release(self, msg: ReleaseEvent) -> None:
        release = release_from_msg(msg)
        self.releases[release.cut_id] = release
        print(f"\nRELEASE {format_release(release)}", flush=True)

    def on_envelope(self, msg: SpeedEnvelope) -> None:
        env = envelope_from_msg(msg)
        if env.status & Status.UPDATED_FROM_MEASUREMENT:
            ahead = env.chainage_name[-1]
            print(
                f"UPDATED {env.cut_id} from a measurement: {ahead} now "
                + "/".join(f"{v:.2f}" for v in env.speed_mps[:, -1])
                + " m/s",
                flush=True,
            )
            return
        self.envelopes[env.cut_id] = env  # measurements are scored against this one
        print(f"ENVELOPE {env.cut_id}", flush=True)
        print("\n".join(format_envelope(env)), flush=True)

    def _on_measurement(self, msg: SpeedMeasurement) -> None:
        m = measurement_from_msg(msg)
        env = self.envelopes.get(m.cut_id)
        if env is None or not env.chainage_m[0] <= m.chainage_m <= env.chainage_m[-1]:
            return
        p05, p50, p95 = (
            float(np.interp(m.chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
        )
        inside = p05 <= m.speed_mps <= p95
        self.scored.append((m.speed_mps - p50, inside))
        print(
            f"MEASURED {m.cut_id} at {m.detector_id} ({m.chainage_m:.0f} m): "
            f"{m.speed_mps:.2f} m/s, predicted {p50:.2f} [{p05:.2f}, {p95:.2f}] "
            f"{'inside' if inside else 'OUTSIDE'} the P5-P95 band",
            flush=True,
        )


def summary(display: Display, client: YardClient) -> str:
    """The validation summary printed at the end."""
    lines = ["", "=" * 72, "Validation summary (measured vs release-time prediction)"]
    if display.scored:
        errors = np.array([e for e, _ in display.scored])
        coverage = np.mean([inside for _, inside in display.scored])
        lines.append(
            f"  {len(errors)} detector readings of {len(display.envelopes)} cuts: "
            f"bias {errors.mean():+.3f} m/s, MAE {np.abs(errors).mean():.3f} m/s, "
            f"RMSE {np.sqrt((errors**2).mean()):.3f} m/s, P5-P95 coverage "
            f"{coverage:.0%}"
        )
    else:
        lines.append("  no detector readings yet (run longer: --duration-s)")
    diag = client.diagnostic_values().get("hump_predictor: validation", {})
    classes = sorted({k.rsplit(".", 1)[0] for k in diag if k.endswith(".n")})
    for cls in classes:
        lines.append(
            f"  node, {cls:16} n={diag[cls + '.n']:>3}  bias {diag[cls + '.bias_mps']} "
            f"MAE {diag[cls + '.mae_mps']} RMSE {diag[cls + '.rmse_mps']} "
            f"coverage {diag[cls + '.coverage_p05_p95']}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns 0 (also after Ctrl-C)."""
    parser = argparse.ArgumentParser(
        prog="hump_predictor.ros.demo", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--duration-s", type=float, default=60.0, help="wall time of the demo [s] (default 60)"
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=4.0,
        help="yard time runs this many times faster than the wall (default 4)",
    )
    parser.add_argument(
        "--release-interval-s",
        type=float,
        default=15.0,
        help="mean time between releases [s of yard time] (default 15)",
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--season", default="summer")
    args = parser.parse_args(argv)
    if not (args.duration_s > 0 and args.rate > 0):
        parser.error("--duration-s and --rate must be > 0")
    rclpy.init()
    node = NodeProcess()  # the declared defaults: config/hump_predictor.yaml
    stream = None
    display = None
    client = None
    interrupted = False

    def stop(signum: int, frame: object) -> None:
        nonlocal interrupted
        interrupted = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        box: list[Display] = []
        client = YardClient("demo_display", on_envelope=lambda m: box[0].on_envelope(m))
        display = Display(client)
        box.append(display)
        print("starting hump_predictor_node on config/hump_predictor.yaml ...", flush=True)
        client.wait_for_node()
        yard_s = args.duration_s * args.rate * 0.6  # leave time for the last cuts to roll
        stream = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "hump_predictor.ros.stream",
                "--duration-s",
                f"{yard_s}",
                "--rate",
                f"{args.rate}",
                "--seed",
                str(args.seed),
                "--season",
                args.season,
                "--release-interval-s",
                f"{args.release_interval_s}",
            ]
        )
        deadline = time.monotonic() + args.duration_s
        while time.monotonic() < deadline and not interrupted:
            client.executor.spin_once(timeout_sec=0.1)
    finally:
        if stream is not None and stream.poll() is None:
            stream.send_signal(signal.SIGINT)
            stream.wait(timeout=10)
        if display is not None and client is not None:
            client.spin_for(1.5)  # the newest diagnostics, with the node's metrics
            print(summary(display, client), flush=True)
        if client is not None:
            client.close()
        code, _ = node.stop()
        rclpy.try_shutdown()
        print(f"hump_predictor_node stopped (exit {code}).", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
