"""Hypothesis strategies over every field of the node's four input messages.

A strategy draws a *spec*: field values, with the stamp, the sequence number and repeated
ids given relative to what was sent before (``("now", offset_s)``, ``"next"``, ``"repeat"``).
``Sender.build`` turns a spec into a ROS message at publish time, so "0.3 s ago" means 0.3 s
before it is sent, and a twin predictor fed the same message at the same moment classifies
it exactly as the node does.  Offsets stay well clear of every time threshold the node
applies (release: 5 s ahead, 60 s old; wind: 2 s ahead), so the classification does not
depend on a few milliseconds of transport.
"""

from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from hump_predictor_msgs.msg import ReleaseEvent, SpeedMeasurement, TrackOccupancy, WindObservation
from hypothesis import strategies as st

from hump_predictor.interface import stamp_message
from hump_predictor.params.config import DEFAULT_YARD_FILE
from hump_predictor.physics.yard import Yard
from hump_predictor.ros.messages import MESSAGES

INT32 = (-(2**31), 2**31 - 1)
UINT32_MAX = 2**32 - 1

SPECIAL_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -0.0, 1e308, -1e308, 5e-324, -1.0, 1e9)
HOSTILE_FLOATS = st.one_of(st.sampled_from(SPECIAL_FLOATS), st.floats(allow_nan=True))
HOSTILE_TEXTS = st.one_of(
    st.sampled_from(["", " ", "\t", "a\nb", "\x00", "é" * 65]),
    st.text(max_size=80),
    st.text(min_size=65, max_size=200),
    st.builds(lambda n: "x" * n, st.integers(1_000, 20_000)),
)
# a stamp: (kind, a, b); offsets [s] avoid the node's thresholds by >= 1.5 s
GOOD_STAMPS = st.one_of(
    st.tuples(st.just("now"), st.floats(-0.5, 0.5), st.just(0)),
    st.tuples(st.just("now"), st.just(-20.0), st.just(0)),
)
HOSTILE_STAMPS = st.one_of(
    st.tuples(
        st.just("now"), st.sampled_from([-3_600.0, -86_400.0 * 400, 600.0, 1e6]), st.just(0)
    ),
    st.tuples(
        st.just("abs"),
        st.sampled_from([0, 1, -1, *INT32]),
        st.sampled_from([0, 999_999_999, 1_000_000_000, UINT32_MAX]),
    ),
)
IDS = st.from_regex(r"\AF[0-9]{1,7}\Z")
YARD = Yard.from_file(DEFAULT_YARD_FILE)
TRACKS = st.sampled_from(YARD.tracks)
# not one of the yard's tracks: empty, blank, padded, numbered beyond the yard, or any text
HOSTILE_TRACKS = st.one_of(
    st.sampled_from(["", " ", "0", "9", "99", " 3", "3 ", "track_3", "1\x00"]), HOSTILE_TEXTS
)


def messages(good: dict, hostile: dict) -> st.SearchStrategy[dict]:
    """Specs: all fields plausible; one field hostile; or every field either, at random."""
    fields = list(good)

    def one_bad(base: dict, name: str, value: object) -> dict:
        return {**base, name: value}

    return st.one_of(
        st.fixed_dictionaries(good),
        st.sampled_from(fields).flatmap(
            lambda name: st.builds(
                one_bad, st.fixed_dictionaries(good), st.just(name), hostile[name]
            )
        ),
        st.fixed_dictionaries({k: st.one_of(good[k], hostile[k]) for k in fields}),
    )


def wind_specs() -> st.SearchStrategy[dict]:
    return messages(
        {
            "stamp": GOOD_STAMPS,
            "frame_id": st.sampled_from(["anemometer_1", "anemometer_2"]),
            "speed": st.floats(0.0, 30.0),
            "direction_from": st.floats(0.0, 360.0),
            "gust": st.one_of(st.just(math.nan), st.floats(30.0, 40.0)),
        },
        {
            "stamp": HOSTILE_STAMPS,
            "frame_id": HOSTILE_TEXTS,
            "speed": HOSTILE_FLOATS,
            "direction_from": HOSTILE_FLOATS,
            "gust": HOSTILE_FLOATS,
        },
    )


def release_specs() -> st.SearchStrategy[dict]:
    return messages(
        {
            "stamp": GOOD_STAMPS,
            "cut_id": IDS,
            "sequence": st.just("next"),
            "speed": st.floats(0.3, 3.0),
            "mass": st.floats(15_000.0, 120_000.0),
            "wagon_count": st.integers(1, 6),
            "loading_state": st.integers(0, 2),
            "frontal_area": st.one_of(st.just(math.nan), st.floats(5.0, 12.0)),
            "drag_coefficient": st.one_of(st.just(math.nan), st.floats(0.8, 1.6)),
            "destination_track": TRACKS,
        },
        {
            "stamp": HOSTILE_STAMPS,
            "cut_id": st.one_of(st.just("repeat"), HOSTILE_TEXTS),
            "sequence": st.one_of(
                st.sampled_from(["repeat", "back", 0, UINT32_MAX]), st.integers(0, UINT32_MAX)
            ),
            "speed": HOSTILE_FLOATS,
            "mass": HOSTILE_FLOATS,
            "wagon_count": st.integers(0, 65_535),
            "loading_state": st.integers(3, 255),
            "frontal_area": HOSTILE_FLOATS,
            "drag_coefficient": HOSTILE_FLOATS,
            "destination_track": HOSTILE_TRACKS,
        },
    )


def measurement_specs(known_cut_ids: list[str]) -> st.SearchStrategy[dict]:
    known = st.sampled_from(known_cut_ids) if known_cut_ids else st.just("F1")
    return messages(
        {
            "stamp": GOOD_STAMPS,
            "cut_id": known,
            "detector_id": st.sampled_from(["radar_1", "radar_2", "radar_3"]),
            "chainage": st.floats(60.0, 340.0),
            "speed": st.floats(0.0, 8.0),
        },
        {
            "stamp": HOSTILE_STAMPS,
            "cut_id": st.one_of(IDS, HOSTILE_TEXTS),
            "detector_id": HOSTILE_TEXTS,
            "chainage": HOSTILE_FLOATS,
            "speed": HOSTILE_FLOATS,
        },
    )


def occupancy_specs() -> st.SearchStrategy[dict]:
    usable_m = min(YARD.route(t).length_m - YARD.route(t).clearance_m for t in YARD.tracks)
    return messages(
        {
            "stamp": GOOD_STAMPS,
            "track": TRACKS,
            "free_length": st.floats(0.0, usable_m),
            "wagons_standing": st.integers(0, 60),
        },
        {
            "stamp": HOSTILE_STAMPS,
            "track": HOSTILE_TRACKS,
            "free_length": st.one_of(HOSTILE_FLOATS, st.floats(usable_m + 200.0, 1e6)),
            "wagons_standing": st.integers(0, 65_535),
        },
    )


class Sender:
    """Builds messages from specs, remembering the last sequence number and cut id."""

    def __init__(self) -> None:
        self.sequence = 0
        self.cut_id = "F0"
        self.used: set[int] = set()

    def fresh_sequence(self) -> int:
        """A sequence number no message has used yet, for a release that must be valid."""
        seq = self.sequence + 1
        while seq in self.used or seq > UINT32_MAX:
            seq = seq + 1 if seq < UINT32_MAX else len(self.used)
        return seq

    @staticmethod
    def stamp(spec: tuple) -> Time:
        kind, a, b = spec
        return (
            Time(sec=a, nanosec=b) if kind == "abs" else stamp_message(time.time() + a, MESSAGES)
        )

    def build(self, kind: str, spec: dict):
        """The ROS message of ``spec``; ``kind`` is wind, release, measurement or occupancy."""
        if kind == "wind":
            msg = WindObservation(
                speed=spec["speed"], direction_from=spec["direction_from"], gust=spec["gust"]
            )
            msg.header.frame_id = spec["frame_id"]
        elif kind == "release":
            msg = ReleaseEvent(
                speed=spec["speed"],
                mass=spec["mass"],
                wagon_count=spec["wagon_count"],
                loading_state=spec["loading_state"],
                frontal_area=spec["frontal_area"],
                drag_coefficient=spec["drag_coefficient"],
                destination_track=spec["destination_track"],
            )
            msg.cut_id = self.cut_id if spec["cut_id"] == "repeat" else spec["cut_id"]
            seq = spec["sequence"]
            if seq == "next":
                seq = min(self.sequence + 1, UINT32_MAX)
            elif seq == "repeat":
                seq = self.sequence
            elif seq == "back":
                seq = max(self.sequence - 3, 0)
            elif seq == "fresh":
                seq = self.fresh_sequence()
            msg.sequence = seq
            self.used.add(seq)
            self.sequence = max(self.sequence, seq) if seq != UINT32_MAX else self.sequence
            self.cut_id = msg.cut_id
        elif kind == "occupancy":
            msg = TrackOccupancy(
                track=spec["track"],
                free_length=spec["free_length"],
                wagons_standing=spec["wagons_standing"],
            )
        else:
            msg = SpeedMeasurement(
                cut_id=spec["cut_id"],
                detector_id=spec["detector_id"],
                chainage=spec["chainage"],
                speed=spec["speed"],
            )
        msg.header.stamp = self.stamp(spec["stamp"])
        return msg
