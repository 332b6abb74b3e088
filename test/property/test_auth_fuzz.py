"""Hypothesis fuzz of the authentication fields (issue 16): wrong lengths, empty values, huge
values, one flipped bit, on every message type (rosbags' classes; the same over DDS to a
running node in test/dds/test_security_auth.py).

For every fuzzed message the verifier never raises, gives exactly the refusal the rules
predict (unauthenticated, unknown_source, unknown_key, bad_signature, replayed; accepted only
when every field is the genuine one), counts it once, and leaves the genuine source's sequence
state as it was: the genuine message is accepted afterwards.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from helpers.profiles import examples
from helpers.releases import release
from hump_predictor.bags.typestore import message_factory
from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    WIND_TYPE,
    Authentication,
    auth_from_msg,
)
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.security.checks import Policy, Refusal, Signer, Verifier
from hump_predictor.security.keys import NO_KEYS, generate
from hump_predictor.service.events import Measurement, Occupancy, WindSample
from hump_predictor.service.predictor import Predictor

NOW = 1_797_000_000.0
FACTORY = message_factory()
KEY = generate("yard", "2026a")
OTHER = generate("yard", "2026b")  # a second valid key id of the same source (rotation)
TRUSTED = NO_KEYS.add("yard", "2026a", KEY.public_bytes).add("yard", "2026b", OTHER.public_bytes)


def _envelope():
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 200})
    return Predictor(config, NOW).on_release(release(1, NOW), NOW + 0.1).envelope


VALUES = {
    WIND_TYPE: WindSample(NOW, "anemometer_1", 4.0, 90.0, 6.0),
    RELEASE_TYPE: release(7, NOW),
    MEASUREMENT_TYPE: Measurement(NOW, "C7", "radar_1", 60.0, 3.9),
    OCCUPANCY_TYPE: Occupancy(NOW, "3", 250.0, 12),
}
GENUINE: dict[str, object] = {}


def genuine(msgtype: str):
    """The signed message of ``msgtype`` (made once)."""
    if msgtype not in GENUINE:
        value = _envelope() if msgtype == ENVELOPE_TYPE else VALUES[msgtype]
        GENUINE[msgtype] = Signer(KEY).message(value, FACTORY)
    return GENUINE[msgtype]


def huge_text(draw_from: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.builds(lambda c, n: c * n, draw_from, st.integers(1_000, 200_000))


def ids(real: str) -> st.SearchStrategy[str]:
    return st.one_of(
        st.just(real),
        st.just(""),
        st.text(max_size=80),
        huge_text(st.characters(min_codepoint=1)),
        st.sampled_from(["yard", "2026a", "2026b", "hump_predictor", " yard", "yard\x00"]),
    )


def codes(real: bytes) -> st.SearchStrategy[bytes]:
    flipped = st.tuples(st.integers(0, 63), st.integers(0, 7)).map(
        lambda ib: real[: ib[0]] + bytes([real[ib[0]] ^ (1 << ib[1])]) + real[ib[0] + 1 :]
    )
    return st.one_of(
        st.just(real),
        st.just(b""),
        st.binary(max_size=200),
        st.binary(min_size=64, max_size=64),
        flipped,
        st.integers(0, 63).map(lambda n: real[:n]),
        st.integers(1, 1000).map(lambda n: real + bytes(n)),
        st.integers(10_000, 1_000_000).map(lambda n: bytes([7]) * n),
    )


def sequences(real: int) -> st.SearchStrategy[int]:
    return st.one_of(
        st.just(real),
        st.integers(0, 2**32 - 1),
        st.sampled_from([0, 2**32 - 1, 2**63 - 1, 2**63, 2**64, -1, 10**30]),
    )


def expected(fuzzed: Authentication, real: Authentication) -> Refusal | None:
    """The verdict the rules give (checks.py's table, in its order)."""
    if not fuzzed.code and not fuzzed.source_id:
        return Refusal.UNAUTHENTICATED
    if fuzzed.source_id != "yard":
        return Refusal.UNKNOWN_SOURCE
    if fuzzed.key_id not in ("2026a", "2026b"):
        return Refusal.UNKNOWN_KEY
    if fuzzed == real:
        return None
    return Refusal.BAD_SIGNATURE


@pytest.mark.parametrize(
    "msgtype", [WIND_TYPE, RELEASE_TYPE, MEASUREMENT_TYPE, OCCUPANCY_TYPE, ENVELOPE_TYPE]
)
@settings(max_examples=examples(150))
@given(data=st.data())
def test_fuzzed_authentication_fields_are_refused_by_their_rule(msgtype: str, data) -> None:
    real_msg = genuine(msgtype)
    real = auth_from_msg(real_msg)
    fuzzed = Authentication(
        source_id=data.draw(ids(real.source_id), "source_id"),
        key_id=data.draw(ids(real.key_id), "key_id"),
        sequence=data.draw(sequences(real.sequence), "sequence"),
        code=data.draw(codes(real.code), "auth_code"),
    )
    msg = dataclasses.replace(
        real_msg,
        source_id=fuzzed.source_id,
        key_id=fuzzed.key_id,
        sequence=fuzzed.sequence,
        auth_code=np.frombuffer(fuzzed.code, dtype=np.uint8).copy(),
    )
    check = Verifier(TRUSTED, Policy(future_tolerance_s=5.0))
    want = expected(fuzzed, real)
    verdict = check.check(msg, msgtype, NOW)  # never raises
    assert verdict.refusal == want
    assert sum(check.counters.values()) == 1
    if want is None:
        assert verdict.authenticated and check.counters["auth_accepted"] == 1
        assert check.check(real_msg, msgtype, NOW).refusal is Refusal.REPLAYED
        return
    assert check.counters[f"auth_refused.{want.value}"] == 1
    # nothing refused moved the source's sequence: the genuine message is still taken
    assert check.check(real_msg, msgtype, NOW).accepted
