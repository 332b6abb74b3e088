"""Parameter attacks and a stateful test of hump_predictor_node over real DDS (issue 7).

- Random ``set_parameters`` batches (atomic and per parameter) of out-of-range values, wrong
  types, wrong units (x1000, /1000), NaN, infinities, half-valid batches, read-only and
  unknown names. After each batch every parameter is read back: a rejected one changed
  nothing; an accepted one changed exactly what it named; the node's values always form a
  configuration its own validation accepts; and the next release is predicted with them.
- A hypothesis ``RuleBasedStateMachine`` interleaves releases (valid and not, to every
  track of the default yard), re-routes, wind, measurements, track occupancy reports,
  parameter batches and lifecycle transitions. After every step: every
  envelope passes the guard, nothing is published while the node is not active, and each
  envelope carries the season, calibration_id and sample count in force at its release.

The node runs unlocked (``calibration.locked: false``) so that calibration batches can be
accepted at all; the shipped default is locked (test_security.py).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import pytest
import rclpy
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    invariant,
    precondition,
    rule,
    run_state_machine_as_test,
)

from helpers.params import write_params
from hump_predictor.checks import InputError
from hump_predictor.interface import envelope_from_msg, to_message
from hump_predictor.params.config import DEFAULT_YARD_FILE, PredictorConfig
from hump_predictor.params.declarations import ParameterSpec, parameter_table
from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import Yard as RouteTree
from hump_predictor.ros.client import NodeProcess, YardClient
from hump_predictor.ros.messages import MESSAGES
from hump_predictor.service.envelope import Status, guard
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample

pytestmark = pytest.mark.slow
SAMPLES = 300
TABLE = parameter_table()
NAMES = sorted(TABLE)
FIGURES = {"batches": 0, "rejected": 0, "accepted": 0, "steps": 0, "reroutes": 0, "reports": 0}
TRACKS = RouteTree.from_file(DEFAULT_YARD_FILE).tracks


def values_for(spec: ParameterSpec) -> st.SearchStrategy[object]:
    """Values for one parameter: plausible, out of range, wrong unit, wrong type, NaN."""
    hostile = st.sampled_from(
        [math.nan, math.inf, -math.inf, -1.0, 0.0, 1e12, "18", True, [1.0, 2.0], ["a"], 7]
    )
    default = spec.default
    kind = spec.kind
    if kind == "float":
        low = spec.low if spec.low is not None else -1e3
        high = spec.high if spec.high is not None else 1e3
        plausible = st.floats(low, high)
        scaled = st.sampled_from([default * 1000.0, default / 1000.0, -default, high * 2 + 1])
        return st.one_of(plausible, plausible, scaled, hostile, st.floats(low, high).map(int))
    if kind == "int":
        low = int(spec.low) if spec.low is not None else 0
        high = int(spec.high) if spec.high is not None else 10
        plausible = st.integers(low, min(high, low + 20_000))
        return st.one_of(plausible, st.sampled_from([high + 1, low - 1, float(default)]), hostile)
    if kind == "bool":
        return st.one_of(st.booleans(), hostile)
    if kind == "str":
        plausible = st.sampled_from(
            [
                "winter",
                "spring",
                "summer",
                "autumn",
                "monsoon",
                "",
                "/nonexistent/season.yaml",
                "/nonexistent/yard.yaml",
                str(DEFAULT_YARD_FILE),
                "yard-v7",
            ]
        )
        return st.one_of(plausible, plausible, st.text(max_size=30), hostile)
    # arrays: mostly structural (read-only)
    return st.one_of(
        st.just(default),
        st.lists(st.floats(0.5, 5.0), min_size=1, max_size=4),
        st.just(["a", "b"]),
        hostile,
    )


@st.composite
def batches(draw) -> dict[str, object]:
    size = draw(st.integers(1, 4))
    out = {}
    for _ in range(size):
        name = draw(
            st.one_of(
                st.sampled_from(NAMES),
                st.sampled_from(NAMES),
                st.sampled_from(["no.such.parameter", "calibration.monsoon.x", "ensemble.sample"]),
            )
        )
        spec = TABLE.get(name)
        out[name] = draw(values_for(spec)) if spec else draw(st.sampled_from([1.0, "x"]))
    return out


def coerced(name: str, value: object) -> object:
    """What the node stores for an accepted value: an int given for a double is the double,
    and a string ends at its first NUL (rcl's strings are C strings: the node is given only
    what comes before it)."""
    spec = TABLE[name]
    if isinstance(value, str):
        return value.split("\x00", 1)[0]
    if spec.kind == "str[]" and isinstance(value, list | tuple):
        return [v.split("\x00", 1)[0] if isinstance(v, str) else v for v in value]
    if spec.kind == "float" and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.kind == "float[]" and all(isinstance(v, int) for v in value):
        return [float(v) for v in value]
    return value


class Yard:
    """The node in its own process, a client, and checks on everything it publishes."""

    def __init__(self, params: Path) -> None:
        self.process = NodeProcess(params)
        self.client = YardClient("attacker", on_envelope=self.on_envelope)
        self.sequence = 0
        self.expect: dict[str, tuple[str, str, int]] = {}  # cut -> (season, id, samples)
        self.mismatches: list[str] = []
        self.received: dict[str, object] = {}
        self.released_at: dict[str, float] = {}  # cut -> time.monotonic() of its release [s]
        self.active = True

    def on_envelope(self, msg) -> None:
        if not self.active:
            self.mismatches.append(f"{msg.cut_id}: published while not active")
        problems = guard(envelope_from_msg(msg))
        if problems:
            self.mismatches.append(f"{msg.cut_id}: guard {problems}")
        if msg.status & Status.UPDATED_FROM_MEASUREMENT:
            return
        want = self.expect.get(msg.cut_id)
        got = (msg.season, msg.calibration_id, msg.samples)
        if want is None or got != want:
            self.mismatches.append(f"{msg.cut_id}: stamped {got}, in force {want}")
        self.received[msg.cut_id] = msg

    def values(self) -> dict[str, object]:
        return {
            k: list(v) if not isinstance(v, str | bool | int | float) else v
            for k, v in self.client.parameters(NAMES).items()
        }

    def release(self, valid: bool = True, reroute: str = "") -> str:
        """Publish a release stamped now, to the next track; a valid one must get its
        envelope.  ``reroute``: the same for an earlier cut, sent to another track."""
        self.sequence += 1
        cut = reroute or f"S{self.sequence:05d}"
        track = TRACKS[self.sequence % len(TRACKS)]
        if reroute and self.received[cut].destination_track == track:
            track = TRACKS[(self.sequence + 1) % len(TRACKS)]
        r = Release(
            time.time(),
            cut,
            self.sequence,
            1.0,
            62_000.0 if valid else 62.0,
            1,
            Loading.LOADED,
            destination_track=track,
        )
        before = self.received.pop(cut, None)
        if not reroute:
            self.released_at[cut] = time.monotonic()
        now = self.values() if valid and self.active else None
        if now is not None:
            active = now["calibration.active_season"]
            self.expect[cut] = (
                active,
                now[f"calibration.{active}.calibration_id"],
                now["ensemble.samples"],
            )
        self.client.release_pub.publish(to_message(r, MESSAGES))
        if now is None:
            self.client.spin_for(0.4)
            assert cut not in self.received
            if before is not None:
                self.received[cut] = before
        elif not self.client.spin_until(lambda: cut in self.received, 15.0):
            rel = self.client.diagnostic_values().get("hump_predictor: releases", {})
            pytest.fail(
                f"no envelope for the valid release {cut}; node alive "
                f"{self.process.alive()}; diagnostics {rel}"
            )
        return cut

    def attack(self, batch: dict[str, object], atomic: bool) -> None:
        """One batch; then the read-back invariants."""
        before = self.values()
        result = self.client.set_parameters(batch, atomic=atomic)
        after = self.values()
        results = [result] if atomic else list(result)
        FIGURES["batches"] += 1
        if atomic:
            accepted = dict(batch) if result.successful else {}
        else:
            accepted = {
                name: v
                for (name, v), r in zip(batch.items(), results, strict=True)
                if r.successful
            }
        FIGURES["accepted" if accepted else "rejected"] += 1
        if accepted.get("calibration.file"):
            pytest.fail(f"a season file that does not exist was accepted: {batch}")
        expected = dict(before)
        for name, value in accepted.items():
            expected[name] = coerced(name, value)
        assert after == expected, (batch, [r.reason for r in results])
        try:
            PredictorConfig.from_parameters(after)
        except InputError as err:
            pytest.fail(f"the node holds values its own validation refuses: {err}")


@pytest.fixture(scope="module")
def yard(tmp_path_factory):
    rclpy.init()
    params = write_params(
        tmp_path_factory.mktemp("attack") / "params.yaml",
        {"ensemble.samples": SAMPLES, "calibration.locked": False},
    )
    state = Yard(params)
    try:
        state.client.wait_for_node()
        yield state
    finally:
        state.client.close()
        code, output = state.process.stop()
        rclpy.try_shutdown()
        print(f"\nparameter batches: {FIGURES}")
    assert "Traceback" not in output and "callback failed" not in output
    assert code == 0, output[-2000:]


NO_SHRINK = {
    "deadline": None,
    "database": None,
    "phases": [Phase.generate],
    "suppress_health_check": list(HealthCheck),
}


def test_parameter_attacks_leave_a_consistent_node(yard: Yard) -> None:
    before = dict(FIGURES)  # the figures add up over the module: count this test's own

    @settings(max_examples=250, **NO_SHRINK)
    @given(batches(), st.booleans())
    def attack(batch: dict[str, object], atomic: bool) -> None:
        yard.attack(batch, atomic)
        yard.release()  # predicted with the values read back, season and samples included

    attack()
    own = {name: FIGURES[name] - before[name] for name in FIGURES}
    assert own["rejected"] > 120 and own["accepted"] > 10, own
    assert yard.mismatches == []


SEASON_BATCHES = [
    {"calibration.active_season": "winter"},
    {"calibration.active_season": "summer"},
    {"calibration.active_season": "monsoon"},  # refused
    {
        "calibration.winter.calibration_id": "winter-v2",
        "calibration.winter.loaded_resistance_mean_permille": 1.9,
    },
    {
        "calibration.winter.calibration_id": "winter-v3",
        "calibration.winter.loaded_resistance_mean_permille": 0.0019,
    },  # a ratio: refused
    {"calibration.summer.calibration_id": "summer-v2", "ensemble.samples": 400},
    {"ensemble.samples": 250, "calibration.summer.empty_resistance_std_permille": -1.0},
    {"ensemble.samples": 350},
]


class NodeMachine(RuleBasedStateMachine):
    """Releases, wind, measurements, parameter batches and lifecycle transitions."""

    yard: Yard

    def __init__(self) -> None:
        super().__init__()
        y = self.yard
        state = y.client.state()
        if state == "inactive":
            assert y.client.transition("activate")
        y.active = True

    @rule(valid=st.booleans())
    def release(self, valid: bool) -> None:
        self.yard.release(valid)

    @rule(speed=st.floats(0.0, 20.0), direction=st.floats(0.0, 360.0))
    def wind(self, speed: float, direction: float) -> None:
        self.yard.client.wind_pub.publish(
            to_message(WindSample(time.time(), "anemometer_1", speed, direction), MESSAGES)
        )
        self.yard.client.spin_for(0.05)

    def rolling(self) -> list[str]:
        """Cuts released less than 20 s ago: still ahead of every parting switch (the first,
        140 m from the crest, is about 40 s away)."""
        now = time.monotonic()
        return [c for c in sorted(self.yard.received) if now - self.yard.released_at[c] < 20.0]

    # The draws of a rule never depend on the node (which cuts it has answered, how long
    # ago): hypothesis replays a test case and must draw the same data; a pick by index
    # among what there is keeps them fixed, and the rule does nothing when there is none.
    @rule(pick=st.integers(0, 1_000))
    def reroute(self, pick: int) -> None:
        """A cut still on its way, sent to another track."""
        rolling = self.rolling()
        if rolling:
            self.yard.release(reroute=rolling[pick % len(rolling)])
            FIGURES["reroutes"] += 1

    @rule(
        track=st.one_of(st.sampled_from(TRACKS), st.sampled_from(["", "99"])),
        free=st.one_of(st.floats(0.0, 600.0), st.sampled_from([-1.0, math.nan, 1e6])),
    )
    def occupancy(self, track: str, free: float) -> None:
        self.yard.client.occupancy_pub.publish(
            to_message(Occupancy(time.time(), track, free, 10), MESSAGES)
        )
        self.yard.client.spin_for(0.05)
        FIGURES["reports"] += 1

    @rule(speed=st.floats(0.0, 8.0), pick=st.integers(0, 4), radar=st.integers(1, 3))
    def measurement(self, speed: float, pick: int, radar: int) -> None:
        latest = sorted(self.yard.received)[-5:]
        if not latest:
            return
        cut = latest[pick % len(latest)]
        self.yard.client.measure_pub.publish(
            to_message(Measurement(time.time(), cut, f"radar_{radar}", 130.0, speed), MESSAGES)
        )
        self.yard.client.spin_for(0.2)

    @rule(batch=st.one_of(st.sampled_from(SEASON_BATCHES), batches()), atomic=st.booleans())
    def parameters(self, batch: dict[str, object], atomic: bool) -> None:
        self.yard.attack(batch, atomic)

    @precondition(lambda self: self.yard.active)
    @rule()
    def deactivate(self) -> None:
        assert self.yard.client.transition("deactivate")
        self.yard.client.spin_for(0.3)  # envelopes already on the wire may still arrive
        self.yard.active = False

    @precondition(lambda self: not self.yard.active)
    @rule()
    def activate(self) -> None:
        assert self.yard.client.transition("activate")
        self.yard.active = True

    @precondition(lambda self: not self.yard.active)
    @rule()
    def cleanup_and_configure(self) -> None:
        assert self.yard.client.transition("cleanup")
        assert self.yard.client.state() == "unconfigured"
        assert self.yard.client.transition("configure")
        assert self.yard.client.state() == "inactive"

    @invariant()
    def published_envelopes_are_sound_and_stamped_in_force(self) -> None:
        FIGURES["steps"] += 1
        assert self.yard.mismatches == []


def test_interleaved_events_parameters_and_lifecycle(yard: Yard) -> None:
    NodeMachine.yard = yard
    before = FIGURES["steps"]
    run_state_machine_as_test(
        NodeMachine, settings=settings(max_examples=8, stateful_step_count=25, **NO_SHRINK)
    )
    assert FIGURES["steps"] - before >= 100
    assert yard.mismatches == []
    assert yard.process.alive()
