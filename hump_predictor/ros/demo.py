"""``make demo``: the live node on the embedded default yard, fed by a synthetic yard.

Starts hump_predictor_node on its default parameters (config/hump_predictor.yaml
documents them) in its own process, and runs a synthetic yard in closed loop with it
(:class:`hump_predictor.synthetic.closed_loop.AdvisedYard`): wind, occupancy reports and
releases from a synthetic day, and detector readings from a truth whose retarders obey the
node's latest advice, as it arrives over DDS.  It shows every cut as it is released to its
destination track and predicted (its coupling point, the entry speeds at its retarders, the
exit-speed advice with its windows, the catch-up check at the parting switch or on the same
track, the flags in words), the final advice each cut's last retarder obeys (after the last
reading ahead of it: a cut is AT RISK only if that advice still is), every detector reading
against its prediction, a running tally of the outcomes at the coupling points, every
occupancy report, and a track fill line from the node's ``tracks`` diagnostics whenever a
track's free length, status or cuts on their way change.  Ends after ``--duration-s`` of
wall time (or Ctrl-C) with the node's validation summary, the tally and the last track
fill, and exits 0.  The live dashboard (``hump-predictor dashboard``, verifying with the
run's keys) serves the same yard at http://127.0.0.1:8080/ meanwhile (``--dashboard-port``;
0 turns it off).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import signal
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, TrackOccupancy

from hump_predictor.dashboard.process import DashboardProcess
from hump_predictor.interface import (
    TOPICS,
    envelope_from_msg,
    measurement_from_msg,
    occupancy_from_msg,
    release_from_msg,
    to_message,
)
from hump_predictor.params.config import PredictorConfig, load_yard
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import COUPLING_POINT, PointKind, Route, Yard
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.ros.node import NODE_NAME
from hump_predictor.ros.qos import PROFILES
from hump_predictor.ros.stream import wall_stamp_s
from hump_predictor.security.keys import write_keyring
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.synthetic.closed_loop import WIND_REGIMES, AdvisedYard, DayPlan, day_stream
from hump_predictor.synthetic.generator import SEASONS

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
    Status.NO_FEASIBLE_EXIT_SPEED: "no exit speed keeps it within both bounds",
    Status.RETARDER_CANNOT_REACH: "may enter a retarder slower than advised",
}
# The bits that put a cut at risk; the others say how the prediction was made.
RISK = (
    Status.CATCH_UP_RISK
    | Status.OVERSPEED_RISK
    | Status.STALL_RISK
    | Status.LOW_ARRIVAL_PROBABILITY
    | Status.NO_FEASIBLE_EXIT_SPEED
    | Status.RETARDER_CANNOT_REACH
)


DEMO_YARD_SOURCE = "demo_yard"
"""Source id the demo's synthetic yard signs as."""


def flags(status: Status) -> str:
    """The set status bits in words (by name for a bit without words), or OK."""
    words = [FLAG_WORDS.get(flag, str(flag.name)) for flag in Status if flag and status & flag]
    return ", ".join(words) if words else "OK"


def format_advice(env: Envelope) -> str:
    """The exit-speed advice of the cut's retarders in one line: advice (window) [m/s]."""
    advice = env.advice
    parts = [
        f"{name} {a:.2f} ({lo:.2f}-{hi:.2f})"
        if math.isfinite(lo)
        else f"{name} {a:.2f} (no window)"
        for name, a, lo, hi in zip(
            advice.name, advice.advice_mps, advice.low_mps, advice.high_mps, strict=True
        )
    ]
    return "  advice [m/s]: " + (", ".join(parts) if parts else "none")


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
    lines.append(format_advice(env))
    lines.append(format_flags(env.status, "before the readings"))
    return lines


def format_flags(status: Status, when: str) -> str:
    """The risk bits in words (``when`` says on what knowledge), then the other bits."""
    risk, notes = status & RISK, status & ~RISK
    line = f"  AT RISK {when}: {flags(risk)}" if risk else f"  no risk {when}"
    return line + (f"; notes: {flags(notes)}" if notes else "")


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


def final_detector(route: Route) -> str:
    """The last detector ahead of the route's last retarder: the advice updated from its
    reading is the one that last retarder obeys ("" if the route has none)."""
    if not route.retarders:
        return ""
    last = route.retarders[-1].chainage_m
    ahead = [p for p in route.points if p.kind is PointKind.DETECTOR and p.chainage_m < last]
    return ahead[-1].name if ahead else ""


STOP_GRACE_S = 120.0  # no coupling reading this long after its latest predicted time: stopped


@dataclass
class Tally:
    """The running outcome of the cuts, from the coupling-point readings, against whether the
    final advice flagged them.

    ``flagged`` holds, per cut, whether its final advice was at risk; ``outcome`` per cut
    ``ok``, ``overspeed`` (coupled above the limit) or ``stopped`` (no coupling reading by
    its latest predicted time plus :data:`STOP_GRACE_S`).
    """

    flagged: dict[str, bool]
    outcome: dict[str, str]

    def line(self, limit_mps: float) -> str:
        """The tally in one line."""
        counts = {k: sum(v == k for v in self.outcome.values()) for k in ("ok", "overspeed")}
        stopped = sum(v == "stopped" for v in self.outcome.values())
        wrong = [c for c, v in self.outcome.items() if v != "ok"]
        flagged_wrong = sum(self.flagged.get(c, False) for c in wrong)
        return (
            f"TALLY {len(self.outcome)} cuts done: {counts['ok'] + counts['overspeed']} "
            f"coupled, {counts['overspeed']} above {limit_mps:.1f} m/s, {stopped} stopped "
            f"short; flagged at their final advice: {sum(self.flagged.values())} cuts, "
            f"{flagged_wrong} of the {len(wrong)} that went wrong"
        )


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
        self.final_detector = {t: final_detector(yard.route(t)) for t in yard.tracks}
        self._last_reading: dict[str, str] = {}  # cut -> its latest detector
        self.tally = Tally({}, {})
        self._now_s = -math.inf  # the newest stamp seen [s since epoch]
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
            detector = self._last_reading.get(env.cut_id, "")
            final = self.final_detector.get(env.destination_track)
            if detector and detector == final and env.cut_id not in self.tally.flagged:
                self.tally.flagged[env.cut_id] = bool(env.status & RISK)
                print(
                    f"ADVICE {env.cut_id} to track {env.destination_track}, final (after "
                    f"{detector}):\n{format_advice(env)}\n"
                    + format_flags(env.status, "after the readings"),
                    flush=True,
                )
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
        self._last_reading[m.cut_id] = m.detector_id
        self._now_s = max(self._now_s, m.stamp_s)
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
            limit = env.coupling_speed_limit_mps
            self.tally.outcome[m.cut_id] = "overspeed" if m.speed_mps > limit else "ok"
            self.stopped_short()
            print(self.tally.line(limit), flush=True)

    def stopped_short(self) -> None:
        """Count the cuts whose coupling reading is overdue as stopped short."""
        for cut_id, env in self.envelopes.items():
            times = env.time_s[np.isfinite(env.time_s)]
            due = env.stamp_s + (float(times.max()) if times.size else 0.0) + STOP_GRACE_S
            if cut_id not in self.tally.outcome and due < self._now_s:
                self.tally.outcome[cut_id] = "stopped"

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


class LiveYard:
    """The closed-loop synthetic yard, live: each event published when its time comes, the
    node's envelopes handed back to the yard as they arrive.

    Stamps follow the wall clock as in ``synth-stream``
    (:func:`~hump_predictor.ros.stream.wall_stamp_s`); an envelope counts for the yard from
    its arrival, in yard time.
    """

    def __init__(self, client: YardClient, yard: AdvisedYard, rate: float) -> None:
        self.yard, self.rate = yard, rate
        self.t0_s, self.t0_wall_s = yard.stream.start_s, time.time()
        self.publishers = {
            WindSample: client.wind_pub,
            Release: client.release_pub,
            Measurement: client.measure_pub,
            Occupancy: client.occupancy_pub,
        }

    def now_s(self) -> float:
        """Yard time [s since epoch]."""
        return self.t0_s + (time.time() - self.t0_wall_s) * self.rate

    def publish_due(self) -> None:
        """Publish every event whose yard time has come."""
        now = self.now_s()
        while (event := self.yard.pop(now)) is not None:
            stamp = wall_stamp_s(event.stamp_s, self.t0_s, self.t0_wall_s, self.rate)
            msg = to_message(dataclasses.replace(event, stamp_s=stamp), MESSAGES)
            self.publishers[type(event)].publish(msg)

    def on_envelope(self, msg: SpeedEnvelope) -> None:
        """Hand an envelope to the yard: its retarders obey the latest advice."""
        self.yard.on_envelope(self.now_s(), envelope_from_msg(msg))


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
    if display.envelopes:
        display.stopped_short()
        limit = next(iter(display.envelopes.values())).coupling_speed_limit_mps
        lines.append("  " + display.tally.line(limit))
    lines.append(
        f"  {display.updates} envelopes updated from detectors; "
        f"{len({r.destination_track for r in display.releases.values()})} tracks used"
    )
    tracks = client.diagnostic_values().get(TRACKS_STATUS, {})
    if tracks:
        lines.append("  " + format_fill(tracks))
    security = client.diagnostic_values().get("hump_predictor: security", {})
    counts = {k: v for k, v in security.items() if k.startswith(("auth_", "unauth"))}
    shown = client.verifier.summary() if client.verifier is not None else {}
    lines.append(
        f"  authentication: node {', '.join(f'{k} {v}' for k, v in counts.items()) or '-'}; "
        f"display {', '.join(f'{k} {v}' for k, v in shown.items()) or '-'}"
    )
    return "\n".join(lines)


def start_dashboard(port: int, trusted: Path) -> DashboardProcess | None:
    """The live dashboard on 127.0.0.1:``port``, verifying with the run's keys; None, with
    a line saying why, when it cannot start (the demo runs on without it)."""
    try:
        dashboard = DashboardProcess(port, args=("--trusted-keys", str(trusted)))
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[-1] if str(exc).strip() else "no output"
        print(f"DASHBOARD not started on port {port}: {first}", flush=True)
        return None
    print(f"DASHBOARD live at {dashboard.url} (open it in a browser)", flush=True)
    return dashboard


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
    parser.add_argument("--season", choices=list(SEASONS), default="summer")
    parser.add_argument(
        "--wind", choices=list(WIND_REGIMES), default="crosswind", help="the day's wind"
    )
    parser.add_argument(
        "--dashboard-port",
        type=int,
        default=8080,
        help="TCP port of the live dashboard on 127.0.0.1 (default 8080; 0: no dashboard)",
    )
    args = parser.parse_args(argv)
    if not (args.duration_s > 0 and args.rate > 0):
        parser.error("--duration-s and --rate must be > 0")
    if not 0 <= args.dashboard_port <= 65535:
        parser.error(f"--dashboard-port {args.dashboard_port} [-] is outside 0..65535")
    rclpy.init()
    # keys made for this run: the yard signs its messages, the node its envelopes, and the
    # display verifies them (README "Security"); they go when the demo ends
    keyring = tempfile.TemporaryDirectory(prefix="hump_demo_keys_")
    key_files, trusted = write_keyring(keyring.name, (DEMO_YARD_SOURCE, NODE_NAME), "demo")
    params = Path(keyring.name) / "params.yaml"
    security = {
        "trusted_keys_file": str(trusted),
        "signing_key_file": str(key_files[NODE_NAME]),
    }
    # the node runs the day's season, as the operators set it (the calibration is locked at
    # run time, not at start-up)
    calibration = {"active_season": args.season}
    node_params = {"security": security, "calibration": calibration}
    params.write_text(yaml.safe_dump({NODE_NAME: {"ros__parameters": node_params}}))
    node = NodeProcess(params)  # the declared defaults (config/hump_predictor.yaml) + keys
    display = None
    client = None
    dashboard: DashboardProcess | None = None
    interrupted = False

    def stop(signum: int, frame: object) -> None:
        nonlocal interrupted
        interrupted = True

    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    try:
        box: list[Display] = []
        yards: list[LiveYard] = []

        def on_envelope(msg: SpeedEnvelope) -> None:
            box[0].on_envelope(msg)
            for live in yards:
                live.on_envelope(msg)

        client = YardClient(
            "demo_display",
            on_envelope=on_envelope,
            signing_key=str(key_files[DEMO_YARD_SOURCE]),
            trusted_keys=str(trusted),
        )
        display = Display(client, load_yard(""))  # the node's yard.file default
        box.append(display)
        print("starting hump_predictor_node on config/hump_predictor.yaml ...", flush=True)
        print(FILL_LEGEND, flush=True)
        client.wait_for_node()
        if args.dashboard_port:
            dashboard = start_dashboard(args.dashboard_port, trusted)
        # releases stop at 60 % of the run, so that the cuts of its first part couple in it
        cuts = max(int(args.duration_s * args.rate * 0.6 / args.release_interval_s), 1)
        config = PredictorConfig.from_parameters(  # the node's, and its yard
            {**defaults(), "calibration.active_season": args.season}
        )
        day = DayPlan(0, args.season, args.wind, cuts, args.seed)
        stream = day_stream(config, day, time.time(), args.release_interval_s)
        yards.append(
            LiveYard(client, AdvisedYard(config, day, stream, cuts, args.seed), args.rate)
        )
        deadline = time.monotonic() + args.duration_s
        while time.monotonic() < deadline and not interrupted:
            yards[0].publish_due()
            client.executor.spin_once(timeout_sec=0.02)
    finally:
        if dashboard is not None:
            dashboard.stop()
        if display is not None and client is not None:
            client.spin_for(1.5)  # the newest diagnostics, with the node's metrics
            print(summary(display, client), flush=True)
        if client is not None:
            client.close()
        code, _ = node.stop()
        rclpy.try_shutdown()
        print(f"hump_predictor_node stopped (exit {code}).", flush=True)
        keyring.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
