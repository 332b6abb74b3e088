"""``make demo``: the live node on the embedded default yard, fed by a synthetic yard.

Starts hump_predictor_node on its default parameters (config/hump_predictor.yaml
documents them) and a synthetic yard stream (``hump-predictor synth-stream``), each in
its own process.  It shows every cut as it is released to its destination track and
predicted (its coupling point, the entry speeds at its retarders, the catch-up check at the
parting switch or on the same track, the flags in words), every detector reading against
its prediction, every occupancy report, and a track fill line from the node's ``tracks``
diagnostics whenever a track's free length, status or cuts on their way change.  Ends after
``--duration-s`` of wall time (or Ctrl-C) with the node's validation summary and the last
track fill, and exits 0.
"""

from __future__ import annotations

import argparse
import math
import signal
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, TrackOccupancy

from hump_predictor.interface import (
    TOPICS,
    envelope_from_msg,
    measurement_from_msg,
    occupancy_from_msg,
    release_from_msg,
)
from hump_predictor.params.config import load_yard
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import COUPLING_POINT, Yard
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.qos import PROFILES
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Release

TRACKS_STATUS = "hump_predictor: tracks"  # the node's track fill diagnostics
FILL_LEGEND = (
    "TRACK FILL lines: each track's free length [m] as the node estimates it (occupancy "
    "reports, cuts coupled since), +n cuts on their way there; then the tracks with no "
    "report yet (unknown) or an old one (stale)"
)


# What each status bit means for the yard, in a few words (see the README's status table).
FLAG_WORDS = {
    Status.WIND_STALE: "wind reading stale",
    Status.WIND_MISSING: "no wind reading",
    Status.UPDATED_FROM_MEASUREMENT: "updated from a detector",
    Status.CATCH_UP_RISK: "may catch up with the cut ahead",
    Status.OVERSPEED_RISK: "may couple too fast",
    Status.STALL_RISK: "may stop short",
    Status.LOW_ARRIVAL_PROBABILITY: "may not reach its coupling point",
    Status.LOADING_UNKNOWN_PRIOR: "loading unknown",
    Status.OVERRIDE_APPLIED: "area or drag overridden",
    Status.TRACK_FILL_STALE: "track fill report stale",
    Status.TRACK_FILL_UNKNOWN: "no track fill report: default free length",
}


def flags(status: Status) -> str:
    """The set status bits in words (by name for a bit without words), or OK."""
    words = [FLAG_WORDS.get(flag, str(flag.name)) for flag in Status if flag and status & flag]
    return ", ".join(words) if words else "OK"


def format_release(release: Release) -> str:
    """One line of release data."""
    loading = release.loading
    label = loading.label if isinstance(loading, Loading) else f"loading_state {loading}"
    return (
        f"{release.cut_id} seq {release.sequence} to track {release.destination_track}: "
        f"{label}, {release.mass_kg / 1000:.1f} t, {release.wagon_count} wagon(s), "
        f"released at {release.speed_mps:.2f} m/s"
    )


def _p5_p50_p95(values: np.ndarray) -> str:
    return "/".join(f"{v:.2f}" for v in values)


def format_envelope(env: Envelope, retarders: Sequence[str]) -> list[str]:
    """The envelope in a few lines: coupling point, braking positions, catch-up, flags.

    ``retarders`` names the retarders of the cut's route, in route order.
    """
    j = len(env.chainage_name) - 1  # the coupling point is the route's last report point
    wind = env.wind_along_track_mps
    label = "tailwind" if wind > 0 else "headwind" if wind < 0 else "calm"
    t50 = env.time_s[1, j]
    when = "-" if math.isnan(t50) else f"{t50:.0f} s"
    entries = ", ".join(
        f"{n} {env.speed_mps[1, env.chainage_name.index(n)]:.2f}"
        for n in retarders
        if n in env.chainage_name
    )
    lines = [
        f"  couples at {env.coupling_chainage_m:.0f} m on track {env.destination_track}: "
        f"speed P5/P50/P95 {_p5_p50_p95(env.speed_mps[:, j])} m/s, P50 after {when}, "
        f"P(arrives) {env.arrival_probability[j]:.2f}, "
        f"P(> {env.coupling_speed_limit_mps:.1f} m/s) {env.coupling_overspeed_probability:.2f}",
        f"  retarder entry P50 [m/s]: {entries or 'none'}; wind {wind:+.1f} m/s ({label})",
    ]
    gap = env.catch_up_gap_p05_s
    if env.catch_up_switch:
        where = (
            f"on track {env.catch_up_switch} (the cut ahead goes there too: order of coupling)"
            if env.catch_up_switch == env.destination_track
            else f"at parting switch {env.catch_up_switch}"
        )
        value = "the cut ahead may block the way" if math.isinf(gap) else f"P5 gap {gap:+.1f} s"
        lines.append(f"  catch-up {where}: {value}")
    lines.append(f"  flags: {flags(env.status)}")
    return lines


def format_fill(values: dict[str, str]) -> str:
    """The per-track fill line from the node's ``tracks`` diagnostics: free length [m] and
    ``+n`` cuts on their way per track, then the tracks whose fill is unknown or stale."""
    tracks = [k.removesuffix(".free_length_m") for k in values if k.endswith(".free_length_m")]
    parts = []
    doubtful: dict[str, list[str]] = {"unknown": [], "stale": []}
    for track in tracks:
        pending = int(values.get(track + ".pending_cuts", "0"))
        parts.append(
            f"{track}:{float(values[track + '.free_length_m']):.0f}"
            + (f"+{pending}" if pending else "")
        )
        status = values.get(track + ".status", "")
        if status in doubtful:
            doubtful[status].append(track)
    notes = [f"{status}: {' '.join(t)}" for status, t in doubtful.items() if t]
    return " | ".join(["TRACK FILL [m free]  " + "  ".join(parts), *notes])


def _fill_key(values: dict[str, str]) -> tuple[tuple[str, str], ...]:
    """What a fill line shows (the report ages left out): a new line only when it changes."""
    shown = (".free_length_m", ".status", ".pending_cuts")
    return tuple(sorted((k, v) for k, v in values.items() if k.endswith(shown)))


@dataclass
class _Reading:
    """One detector reading of a cut, scored against the cut's release-time envelope."""

    detector: str
    chainage_m: float
    speed_mps: float
    band_mps: tuple[float, float, float]  # P5, P50, P95 at the detector [m/s]

    @property
    def inside(self) -> bool:
        return self.band_mps[0] <= self.speed_mps <= self.band_mps[2]


def format_readings(env: Envelope, readings: list[_Reading], updated: str) -> list[str]:
    """A cut's detector readings in two lines or three: the count and bias, the readings
    outside the P5-P95 band, and the last reading against its prediction.

    ``env`` is the cut's release-time envelope; ``updated`` its coupling-point prediction
    after the online updates ("" if none).
    """
    inside = sum(r.inside for r in readings)
    errors = [r.speed_mps - r.band_mps[1] for r in readings]
    last = readings[-1]
    lines = [
        f"MEASURED {env.cut_id} to track {env.destination_track}: {len(readings)} reading(s), "
        f"{inside} inside the P5-P95 band, bias {np.mean(errors):+.2f} m/s",
    ]
    outside = [r for r in readings if not r.inside]
    if outside:
        lines.append(
            "  outside: "
            + ", ".join(
                f"{r.detector} {r.speed_mps:.2f} [{r.band_mps[0]:.2f}, {r.band_mps[2]:.2f}]"
                for r in outside
            )
        )
    band = f"{last.band_mps[1]:.2f} [{last.band_mps[0]:.2f}, {last.band_mps[2]:.2f}]"
    expected = f"{env.coupling_chainage_m:.0f} m"
    if last.detector == COUPLING_POINT:
        lines.append(
            f"  coupled at {last.chainage_m:.0f} m (expected at {expected}) at "
            f"{last.speed_mps:.2f} m/s; predicted there at release {band}"
            + (f"; at {expected} after the updates {updated}" if updated else "")
        )
    else:
        lines.append(
            f"  last reading {last.detector} {last.speed_mps:.2f} m/s, predicted {band}; "
            "no coupling reading (still rolling, or stopped short)"
            + (f"; at {expected} after the updates {updated}" if updated else "")
        )
    return lines


class Display:
    """Prints releases, envelopes, detector readings, occupancy reports and the track fill."""

    def __init__(self, client: YardClient, yard: Yard) -> None:
        self.retarders = {t: tuple(r.name for r in yard.route(t).retarders) for t in yard.tracks}
        self.envelopes: dict[str, Envelope] = {}
        self.releases: dict[str, Release] = {}
        self.scored: list[tuple[float, bool]] = []
        self.updates = 0
        # a cut's readings, shown together once it couples (or at the end)
        self._readings: dict[str, list[_Reading]] = {}
        self._updated: dict[str, str] = {}  # cut -> its latest updated coupling prediction
        self._fill_shown: tuple[tuple[str, str], ...] = ()
        self._reported: dict[str, tuple[float, int]] = {}  # track -> its last report shown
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
        node.create_subscription(
            TrackOccupancy,
            TOPICS["track_occupancy"],
            self._on_occupancy,
            PROFILES["track_occupancy"],
        )
        node.create_subscription(
            DiagnosticArray, TOPICS["diagnostics"], self._on_diagnostics, PROFILES["diagnostics"]
        )
        self.client = client

    def _on_release(self, msg: ReleaseEvent) -> None:
        release = release_from_msg(msg)
        earlier = self.releases.get(release.cut_id)
        self.releases[release.cut_id] = release
        if earlier is not None and earlier.destination_track != release.destination_track:
            print(
                f"\nREROUTE {release.cut_id} seq {release.sequence}: the sorting plan moves it "
                f"from track {earlier.destination_track} to {release.destination_track} (a new "
                "envelope follows unless the node refuses it as too late)",
                flush=True,
            )
            return
        print(f"\nRELEASE {format_release(release)}", flush=True)

    def on_envelope(self, msg: SpeedEnvelope) -> None:
        env = envelope_from_msg(msg)
        j = len(env.chainage_name) - 1
        if env.status & Status.UPDATED_FROM_MEASUREMENT:
            self.updates += 1
            if env.chainage_name[j] == COUPLING_POINT:
                self._updated[env.cut_id] = (
                    f"{env.speed_mps[1, j]:.2f} [{env.speed_mps[0, j]:.2f}, "
                    f"{env.speed_mps[2, j]:.2f}]"
                )
            return
        self.envelopes[env.cut_id] = env  # readings are scored against this one
        self._updated.pop(env.cut_id, None)
        print(f"ENVELOPE {env.cut_id} to track {env.destination_track}", flush=True)
        retarders = self.retarders.get(env.destination_track, ())
        print("\n".join(format_envelope(env, retarders)), flush=True)

    def _on_measurement(self, msg: SpeedMeasurement) -> None:
        m = measurement_from_msg(msg)
        env = self.envelopes.get(m.cut_id)
        if env is None or not env.chainage_m[0] <= m.chainage_m <= env.chainage_m[-1]:
            return
        p05, p50, p95 = (
            float(np.interp(m.chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
        )
        reading = _Reading(m.detector_id, m.chainage_m, m.speed_mps, (p05, p50, p95))
        self.scored.append((m.speed_mps - p50, reading.inside))
        self._readings.setdefault(m.cut_id, []).append(reading)
        if m.detector_id == COUPLING_POINT:
            self.show_readings(m.cut_id)

    def show_readings(self, cut_id: str) -> None:
        """Print a cut's readings so far and forget them."""
        readings = self._readings.pop(cut_id, [])
        if readings:
            env = self.envelopes[cut_id]
            lines = format_readings(env, readings, self._updated.pop(cut_id, ""))
            print("\n".join(lines), flush=True)

    def show_all_readings(self) -> None:
        """Print the readings of the cuts that have not coupled (yet)."""
        for cut_id in list(self._readings):
            self.show_readings(cut_id)

    def _on_occupancy(self, msg: TrackOccupancy) -> None:
        occ = occupancy_from_msg(msg)
        shown = (occ.free_length_m, occ.wagons_standing)
        if self._reported.get(occ.track) == shown:
            return  # a periodic report of an unchanged track
        self._reported[occ.track] = shown
        print(
            f"OCCUPANCY track {occ.track}: {occ.free_length_m:.0f} m free, "
            f"{occ.wagons_standing} wagon(s) standing (track circuits)",
            flush=True,
        )

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name != TRACKS_STATUS:
                continue
            values = {kv.key: kv.value for kv in status.values}
            key = _fill_key(values)
            if key and key != self._fill_shown:
                self._fill_shown = key
                print(format_fill(values), flush=True)


def summary(display: Display, client: YardClient) -> str:
    """The validation summary printed at the end."""
    display.show_all_readings()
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
            f"  node, {cls:24} n={diag[cls + '.n']:>3}  bias {diag[cls + '.bias_mps']} "
            f"MAE {diag[cls + '.mae_mps']} RMSE {diag[cls + '.rmse_mps']} "
            f"coverage {diag[cls + '.coverage_p05_p95']}"
        )
    lines.append(
        f"  {display.updates} envelopes updated from detectors; "
        f"{len({r.destination_track for r in display.releases.values()})} tracks used"
    )
    tracks = client.diagnostic_values().get(TRACKS_STATUS, {})
    if tracks:
        lines.append("  " + format_fill(tracks))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns 0 (also after Ctrl-C)."""
    parser = argparse.ArgumentParser(
        prog="hump_predictor.ros.demo", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--duration-s",
        type=float,
        default=360.0,
        help="wall time of the demo [s] (default 360: a cut couples 3-5 minutes after its "
        "release, so the first ones couple and the tracks fill before the end)",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=1.0,
        help="yard time runs this many times faster than the wall (default 1). The stamps "
        "are compressed with it, so above 1 the node sees cuts released closer together "
        "than the yard releases them: its catch-up checks then flag cuts that would not meet",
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
        display = Display(client, load_yard(""))  # the node's yard.file default
        box.append(display)
        print("starting hump_predictor_node on config/hump_predictor.yaml ...", flush=True)
        print(FILL_LEGEND, flush=True)
        client.wait_for_node()
        # releases stop at 60 % of the run, so that the cuts of its first part couple in it
        yard_s = args.duration_s * args.rate * 0.6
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
