"""Fuzzing hump_predictor_node over real DDS: every field of every input message.

The node runs in its own process. Hypothesis draws batches of messages (NaN, +/-inf, huge,
zero and negative numbers; empty, blank, control-character and huge strings; zero, invalid,
future and very old stamps; repeated, backward and extreme sequence numbers; unknown cut ids;
unknown, empty and padded track names) and this process publishes them, one topic at a
time. A twin ``Predictor`` here gets the same messages at the same moments, so after every
batch the node's diagnostics must count exactly what the twin counts, reception and every
rejection by kind. Every envelope the node publishes must pass the output guard. Probe
releases, valid and interleaved with the fuzz, must be answered, and (once the wind is
settled) answered with the core's values.

At least ``--fuzz-messages`` messages per topic (default 2,000; ``make fuzz`` sends 20,000).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from hump_predictor_msgs.msg import SpeedEnvelope, TrackOccupancy, WindObservation
from hypothesis import HealthCheck, Phase, given, settings
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message

from helpers.fuzz import (
    YARD,
    Sender,
    measurement_specs,
    occupancy_specs,
    release_specs,
    wind_specs,
)
from helpers.params import write_params
from hump_predictor.interface import (
    envelope_from_msg,
    measurement_from_msg,
    occupancy_from_msg,
    release_from_msg,
    wind_from_msg,
)
from hump_predictor.params.config import PredictorConfig, parameters_from_file
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.service.envelope import Status, guard
from hump_predictor.service.predictor import Predictor

pytestmark = pytest.mark.slow
SAMPLES = 300
# messages between two settles; occupancy stays below the depth of the node's reader (100)
BATCH = {"wind": 100, "release": 250, "measurement": 250, "occupancy": 80}
KINDS = tuple(BATCH)
# diagnostics keys of the wind and releases reports that are not counters
NOT_COUNTERS = {
    "status",
    "along_track_mps",
    "sigma_mps",
    "samples",
    "age_s",
    "level",
    "message",
    "hardware_id",
}


class Fuzz:
    """The node, its twin, and what was sent and received."""

    def __init__(self, params: Path, process: NodeProcess) -> None:
        self.process = process
        # unsigned, to a node in the explicit unauthenticated mode: the predictor's own
        # checks are fuzzed here, the authentication fields in test/property/test_auth_fuzz.py
        # and test/dds/test_security_auth.py
        self.client = YardClient("fuzzer", on_envelope=lambda msg: None, signing_key="")
        # a reader deep enough for every envelope of the run: a KEEP_LAST reader that is not
        # read while the fuzzer publishes would drop the oldest ones silently
        self.client.node.create_subscription(
            SpeedEnvelope,
            "envelope",
            self.on_envelope,
            QoSProfile(
                depth=100_000,
                history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE,
            ),
        )
        self.twin = Predictor(
            PredictorConfig.from_parameters(parameters_from_file(params)), time.time()
        )
        self.sender = Sender()
        self.sent = dict.fromkeys(KINDS, 0)  # probes included
        self.fuzzed = dict.fromkeys(KINDS, 0)
        self.cut_ids: list[str] = []  # accepted by the twin, for measurements to refer to
        self.probes: dict[str, object] = {}  # probe cut id -> twin envelope or None (unchecked)
        self.envelopes: list = []
        self.guard_problems: list[tuple[str, list[str]]] = []
        self.probe_count = 0
        # wind: a reliable, deep writer into the node's best-effort reader; events as the yard
        self.wind_pub = self.client.node.create_publisher(
            WindObservation,
            "wind",
            QoSProfile(
                depth=1000, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE
            ),
        )
        # occupancy: transient local as the node asks, deeper than a batch
        self.occupancy_pub = self.client.node.create_publisher(
            TrackOccupancy,
            "track_occupancy",
            QoSProfile(
                depth=1000,
                history=HistoryPolicy.KEEP_LAST,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
        )

    def on_envelope(self, msg) -> None:
        envelope = envelope_from_msg(msg)
        self.envelopes.append(msg)
        problems = guard(envelope)
        if problems:
            self.guard_problems.append((msg.cut_id, problems))

    def send(self, kind: str, spec: dict, fuzzed: bool = True) -> object:
        """Publish one message and give the twin the same; returns the twin's outcome."""
        msg = self.sender.build(kind, spec)
        # the twin gets what the node gets: CDR strings end at the first NUL character
        seen = deserialize_message(serialize_message(msg), type(msg))
        now = time.time()
        if kind == "wind":
            self.wind_pub.publish(msg)
            outcome = self.twin.on_wind(wind_from_msg(seen), now)
            time.sleep(0.0005)  # the node's wind reader is best effort: never flood it
        elif kind == "occupancy":
            self.occupancy_pub.publish(msg)
            outcome = self.twin.on_occupancy(occupancy_from_msg(seen), now)
        elif kind == "release":
            self.client.release_pub.publish(msg)
            outcome = self.twin.on_release(release_from_msg(seen), now)
            if outcome.envelope is not None:
                self.cut_ids.append(seen.cut_id)
        else:
            self.client.measure_pub.publish(msg)
            outcome = self.twin.on_measurement(measurement_from_msg(seen), now)
        self.sent[kind] += 1
        if fuzzed:
            self.fuzzed[kind] += 1
        return outcome

    def probe(self, exact: bool) -> None:
        """A valid release; with ``exact``, its envelope must equal the twin's."""
        self.probe_count += 1
        cut = f"PROBE{self.probe_count}"
        spec = {
            "stamp": ("now", 0.0, 0),
            "cut_id": cut,
            "sequence": "fresh",
            "speed": 1.1,
            "mass": 62_000.0,
            "wagon_count": 2,
            "loading_state": 2,
            "frontal_area": math.nan,
            "drag_coefficient": math.nan,
            "destination_track": YARD.tracks[self.probe_count % len(YARD.tracks)],
        }
        outcome = self.send("release", spec, fuzzed=False)
        assert outcome.envelope is not None, outcome
        self.probes[cut] = outcome.envelope if exact else None

    def node_counters(self) -> dict[str, int]:
        diag = self.client.diagnostic_values()
        out = {}
        for report in ("hump_predictor: wind", "hump_predictor: releases"):
            for key, value in diag.get(report, {}).items():
                if key not in NOT_COUNTERS:
                    out[key] = int(value)
        # the tracks report: its counters, beside each track's fill (<track>.free_length_m ...)
        for key, value in diag.get("hump_predictor: tracks", {}).items():
            if key.startswith("occupancy_"):
                out[key] = int(value)
        return out

    def twin_counters(self) -> dict[str, int]:
        return {k: v for k, v in self.twin.counters.items() if v}

    def settle(self, timeout_s: float = 60.0) -> None:
        """Until the node has counted everything sent, then its counters must be the twin's."""
        expected = self.twin_counters()
        envelopes = expected.get("envelopes", 0) + expected.get("updates", 0)

        def caught_up() -> bool:
            counts = self.node_counters()
            return (
                counts.get("wind_received", 0) == self.sent["wind"]
                and counts.get("releases_received", 0) == self.sent["release"]
                and counts.get("measurements_received", 0) == self.sent["measurement"]
                and counts.get("occupancy_received", 0) == self.sent["occupancy"]
                and len(self.envelopes) >= envelopes
            )

        if not self.client.spin_until(caught_up, timeout_s):
            counts = self.node_counters()
            got = [
                counts.get(f"{k}_received")
                for k in ("wind", "releases", "measurements", "occupancy")
            ]
            pytest.fail(
                f"node did not catch up: received {got} of {self.sent}; envelopes "
                f"{len(self.envelopes)} of {envelopes}"
            )
        self.client.spin_for(1.2)  # the next diagnostics, after the last envelope
        counts = self.node_counters()
        differ = {
            k: (counts.get(k), expected.get(k))
            for k in set(counts) | set(expected)
            if counts.get(k) != expected.get(k)
        }
        assert differ == {}, f"node vs twin: {differ}"
        assert len(self.envelopes) == envelopes  # one per valid release or update, no more
        assert self.guard_problems == []
        assert self.process.alive()


@pytest.fixture(scope="module")
def fuzz(tmp_path_factory):
    rclpy.init()
    params = write_params(
        tmp_path_factory.mktemp("fuzz") / "params.yaml",
        {"ensemble.samples": SAMPLES, "security.require_authentication": False},
    )
    process = NodeProcess(params)
    state = None
    try:
        state = Fuzz(params, process)
        state.client.wait_for_node()
        yield state
    finally:
        if state is not None:
            state.client.close()
        code, output = process.stop()
        rclpy.try_shutdown()
    assert "Traceback" not in output and "callback failed" not in output
    assert code == 0, output[-2000:]


def run_topic(
    fuzz: Fuzz, kind: str, spec, request: pytest.FixtureRequest, exact_probes: bool
) -> None:
    """Publish ``--fuzz-messages`` hypothesis examples of ``spec``, settling every batch."""
    count = request.config.getoption("--fuzz-messages")

    # one example is one message; no shrinking: the node's state moves on with every message
    @settings(
        max_examples=count,
        deadline=None,
        database=None,
        phases=[Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(spec)
    def one_message(s: dict) -> None:
        fuzz.send(kind, s)
        if fuzz.fuzzed[kind] % 50 == 0:
            fuzz.probe(exact_probes)
        if fuzz.fuzzed[kind] % BATCH[kind] == 0:
            fuzz.settle()

    one_message()
    fuzz.settle()
    assert fuzz.fuzzed[kind] >= count


def test_fuzzed_wind(fuzz: Fuzz, request: pytest.FixtureRequest) -> None:
    # probes interleave with wind on another topic: the node may take them in another
    # order than the twin, which changes their wind, so they are checked for answer and guard
    run_topic(fuzz, "wind", wind_specs(), request, exact_probes=False)


def test_fuzzed_releases(fuzz: Fuzz, request: pytest.FixtureRequest) -> None:
    run_topic(fuzz, "release", release_specs(), request, exact_probes=True)
    # unknown and empty tracks were drawn, and counted as the twin counts them (settle)
    assert fuzz.twin.counters["release_rejected.unknown_track"] > 0
    assert fuzz.twin.counters["reroutes"] > 0  # a repeated cut id sent to another track


def test_fuzzed_measurements(fuzz: Fuzz, request: pytest.FixtureRequest) -> None:
    assert len(fuzz.cut_ids) > 20  # releases the measurements can refer to
    run_topic(
        fuzz, "measurement", measurement_specs(fuzz.cut_ids[-200:]), request, exact_probes=True
    )
    assert fuzz.twin.counters["measurements_scored"] > 0  # some got through to the scoring


def test_fuzzed_occupancy(fuzz: Fuzz, request: pytest.FixtureRequest) -> None:
    # probes on the release topic interleave with the reports: the node may take them in
    # another order than the twin, which moves their coupling point; so answer and guard only
    run_topic(fuzz, "occupancy", occupancy_specs(), request, exact_probes=False)
    counts = fuzz.twin.counters
    assert counts["occupancy_rejected.unknown_track"] > 0
    assert (
        counts["occupancy_received"]
        - sum(v for k, v in counts.items() if k.startswith("occupancy_rejected."))
        > 0
    )  # some reports were taken


def test_probes_answered_with_the_cores_values(fuzz: Fuzz) -> None:
    """During and after the fuzz the node answered every valid probe, as the core does."""
    for _ in range(3):
        fuzz.probe(exact=True)
    fuzz.settle()
    received = {}  # each cut's release-time envelope (updates come later, flagged)
    for m in fuzz.envelopes:
        if not m.status & Status.UPDATED_FROM_MEASUREMENT:
            received.setdefault(m.cut_id, envelope_from_msg(m))
    exact = 0
    for cut, want in fuzz.probes.items():
        assert cut in received, cut
        if want is None:
            continue
        got = received[cut]
        for name in ("speed_mps", "time_s", "energy_j", "arrival_probability"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name), name)
        assert (got.season, got.calibration_id, int(got.status)) == (
            want.season,
            want.calibration_id,
            int(want.status),
        )
        exact += 1
    # every probe sent with exact=True was compared: those of the release and measurement
    # topics and the last three, half of all (wind and occupancy probes are not)
    assert exact >= fuzz.probe_count // 2
    counts = fuzz.node_counters()
    print(
        f"\nfuzzed messages: {fuzz.fuzzed}; envelopes {len(fuzz.envelopes)}; "
        f"probes {fuzz.probe_count} ({exact} compared with the core); counters {counts}"
    )
    assert counts.get("callback_exceptions", 0) == 0 and counts.get("guard_failures", 0) == 0
