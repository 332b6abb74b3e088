"""Authenticated messages (issue 16): canonical encoding, signatures, key files, rotation and
every refusal reason of the verifier, on rosbags' message classes (no ROS here; the same
checks on rclpy's messages run in test/dds/test_security_auth.py)."""

from __future__ import annotations

import dataclasses
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from helpers.releases import release
from hump_predictor.bags.typestore import MSG_DIR, message_factory
from hump_predictor.checks import InputError
from hump_predictor.interface import (
    ENVELOPE_TYPE,
    MEASUREMENT_TYPE,
    OCCUPANCY_TYPE,
    RELEASE_TYPE,
    ROLE_TYPES,
    WIND_TYPE,
    to_message,
)
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.security.canonical import FIELDS, canonical_bytes
from hump_predictor.security.checks import Policy, Refusal, Signer, Verifier
from hump_predictor.security.endpoints import AGED_TYPES, node_keys, node_policy
from hump_predictor.security.keys import (
    MAX_KEYS_PER_SOURCE,
    NO_KEYS,
    check_mode,
    generate,
    load_signing_key,
    load_trusted_keys,
    write_signing_key,
    write_trusted_keys,
)
from hump_predictor.service.events import Measurement, Occupancy, WindSample

NOW = 1_797_000_000.0
FACTORY = message_factory()


def envelope_value():
    """A real envelope of the default yard (the predictor's own output)."""
    from hump_predictor.service.predictor import Predictor

    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 200})
    return Predictor(config, NOW).on_release(release(1, NOW), NOW + 0.1).envelope


VALUES = {
    WIND_TYPE: WindSample(NOW, "anemometer_1", 4.0, 90.0, 6.0),
    RELEASE_TYPE: release(7, NOW),
    MEASUREMENT_TYPE: Measurement(NOW, "C7", "radar_1", 60.0, 3.9),
    OCCUPANCY_TYPE: Occupancy(NOW, "3", 250.0, 12),
}


@pytest.fixture(scope="module")
def values():
    return {**VALUES, ENVELOPE_TYPE: envelope_value()}


@pytest.fixture
def yard():
    return generate("yard", "2026a")


def verifier(*keys, **policy) -> Verifier:
    trusted = NO_KEYS
    for key in keys:
        trusted = trusted.add(key.source_id, key.key_id, key.public_bytes)
    return Verifier(trusted, Policy(**{"future_tolerance_s": 5.0, **policy}))


# -- canonical encoding -------------------------------------------------------------------
def _msg_fields(msgtype: str) -> list[str]:
    """The field names of a .msg file, in order (constants and comments left out)."""
    text = (MSG_DIR / f"{msgtype.rsplit('/', 1)[1]}.msg").read_text()
    names = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line and "=" not in line:
            names.append(line.split()[1])
    return names


@pytest.mark.parametrize("msgtype", list(ROLE_TYPES.values()))
def test_the_encoding_covers_every_field_but_the_code_in_msg_order(msgtype: str) -> None:
    fields = _msg_fields(msgtype)
    assert fields[-1] == "auth_code"
    assert [name for name, _ in FIELDS[msgtype]] == fields[:-1]


@pytest.mark.parametrize("msgtype", list(ROLE_TYPES.values()))
def test_signed_messages_verify_and_every_changed_field_breaks_them(
    msgtype: str, values, yard
) -> None:
    signer = Signer(yard)
    msg = signer.message(values[msgtype], FACTORY)
    assert len(bytes(msg.auth_code)) == 64 and msg.source_id == "yard"
    assert verifier(yard).check(msg, msgtype, NOW).accepted
    for name, kind in FIELDS[msgtype]:
        tampered = signer.message(values[msgtype], FACTORY)
        tampered.auth_code = msg.auth_code  # the genuine code, then one field changed
        tampered.sequence = msg.sequence
        value = getattr(tampered, name)
        if kind == "header":
            value.stamp.nanosec = (value.stamp.nanosec + 1) % 1_000_000_000
        elif kind == "str":
            setattr(tampered, name, value + "x")
        elif kind == "int":
            setattr(tampered, name, int(value) + 1)
        elif kind == "f64":
            setattr(tampered, name, float(value) + 0.001 if math.isfinite(value) else 0.0)
        elif kind == "f64[]":
            setattr(tampered, name, np.append(np.asarray(value, dtype=float), 0.0))
        elif kind == "str[]":
            setattr(tampered, name, [*value, "x"])
        verdict = verifier(yard).check(tampered, msgtype, NOW)
        expected = {"source_id": Refusal.UNKNOWN_SOURCE, "key_id": Refusal.UNKNOWN_KEY}
        assert verdict.refusal is expected.get(name, Refusal.BAD_SIGNATURE), name


def test_a_signature_never_verifies_as_another_message_type(yard) -> None:
    wind = Signer(yard).message(VALUES[WIND_TYPE], FACTORY)
    assert WIND_TYPE.encode() in canonical_bytes(wind, WIND_TYPE)[:80]  # the domain prefix
    # a wind message presented on the occupancy topic: its fields do not even fit
    assert verifier(yard).check(wind, OCCUPANCY_TYPE, NOW).refusal is Refusal.BAD_SIGNATURE


def test_the_encoding_is_the_same_after_a_cdr_round_trip(values, yard) -> None:
    from hump_predictor.bags.typestore import typestore

    store = typestore()
    for msgtype, value in values.items():
        msg = Signer(yard).message(value, FACTORY)
        back = store.deserialize_cdr(store.serialize_cdr(msg, msgtype), msgtype)
        assert canonical_bytes(back, msgtype) == canonical_bytes(msg, msgtype)
        assert verifier(yard).check(back, msgtype, NOW).accepted


def test_a_release_keeps_its_own_sequence_and_others_are_numbered_per_type(yard) -> None:
    signer = Signer(yard)
    assert signer.message(release(41, NOW), FACTORY).sequence == 41
    winds = [signer.message(VALUES[WIND_TYPE], FACTORY).sequence for _ in range(3)]
    occupancy = signer.message(VALUES[OCCUPANCY_TYPE], FACTORY).sequence
    assert winds == [1, 2, 3] and occupancy == 1


# -- key files ------------------------------------------------------------------------------
def test_key_files_round_trip(tmp_path: Path, yard) -> None:
    path = write_signing_key(tmp_path / "yard.key", yard)
    assert os.stat(path).st_mode & 0o777 == 0o600
    again = load_signing_key(path)
    assert (again.source_id, again.key_id, again.public_bytes) == (
        "yard",
        "2026a",
        yard.public_bytes,
    )
    trusted = write_trusted_keys(
        tmp_path / "trusted.json", NO_KEYS.add("yard", "2026a", yard.public_bytes)
    )
    assert os.stat(trusted).st_mode & 0o777 == 0o644
    keys = load_trusted_keys(trusted)
    msg = Signer(again).message(VALUES[WIND_TYPE], FACTORY)
    assert Verifier(keys).check(msg, WIND_TYPE, NOW).accepted
    with pytest.raises(FileExistsError):
        write_signing_key(path, yard)  # never overwrites a key


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644, 0o660, 0o601])
def test_a_private_key_open_to_group_or_others_is_refused_naming_file_and_mode(
    tmp_path: Path, yard, mode: int
) -> None:
    path = write_signing_key(tmp_path / "yard.key", yard)
    os.chmod(path, mode)
    with pytest.raises(InputError) as err:
        load_signing_key(path)
    assert str(path) in str(err.value) and f"mode {mode:04o}" in str(err.value)


@pytest.mark.parametrize("mode", [0o664, 0o646, 0o666])
def test_a_trusted_keys_file_others_may_write_is_refused(tmp_path: Path, yard, mode: int) -> None:
    path = write_trusted_keys(tmp_path / "t.json", NO_KEYS.add("yard", "k", yard.public_bytes))
    os.chmod(path, mode)
    with pytest.raises(InputError, match=re.escape(f"mode {mode:04o}")):
        load_trusted_keys(path)
    os.chmod(path, 0o444)  # read-only for all is fine: public keys
    check_mode(path, private=False)


@pytest.mark.parametrize(
    "content",
    [
        "",
        "{",
        "[]",
        '{"format": "other"}',
        '{"format": "hump_predictor trusted keys 1"}',
        '{"format": "hump_predictor trusted keys 1", "sources": {"a": {"k": "!!"}}}',
        '{"format": "hump_predictor trusted keys 1", "sources": {"a": {"k": "AAAA"}}}',
    ],
)
def test_malformed_trusted_keys_files_are_refused_by_name(tmp_path: Path, content: str) -> None:
    path = tmp_path / "t.json"
    path.write_text(content)
    os.chmod(path, 0o644)
    with pytest.raises(InputError, match=re.escape(str(path))):
        load_trusted_keys(path)


def test_rotation_two_key_ids_are_valid_at_once_never_three(yard) -> None:
    new = generate("yard", "2026b")
    both = NO_KEYS.add("yard", "2026a", yard.public_bytes).add("yard", "2026b", new.public_bytes)
    check = Verifier(both)
    assert check.check(Signer(yard).message(VALUES[WIND_TYPE], FACTORY), WIND_TYPE, NOW).accepted
    later = Signer(new).message(dataclasses.replace(VALUES[WIND_TYPE], stamp_s=NOW + 1), FACTORY)
    later.sequence = 2
    later = Signer(new).sign(later, WIND_TYPE, FACTORY)  # the new key continues the count
    assert check.check(later, WIND_TYPE, NOW + 1).accepted
    with pytest.raises(InputError, match=f"at most {MAX_KEYS_PER_SOURCE} key ids"):
        both.add("yard", "2026c", generate("yard", "2026c").public_bytes)
    retired = both.retire("yard", "2026a")
    old = Signer(yard).message(VALUES[WIND_TYPE], FACTORY)
    assert Verifier(retired).check(old, WIND_TYPE, NOW).refusal is Refusal.UNKNOWN_KEY


def test_the_node_refuses_to_start_without_key_files_unless_told(tmp_path: Path) -> None:
    config = PredictorConfig.from_parameters(defaults()).security
    with pytest.raises(InputError, match=re.escape("security.trusted_keys_file")):
        node_keys(config)
    open_mode = dataclasses.replace(config, require_authentication=False)
    check, signer = node_keys(open_mode)
    assert (
        signer is None
        and check.check(to_message(release(1, NOW), FACTORY), RELEASE_TYPE, NOW).accepted
    )
    assert node_policy(config).aged_types == AGED_TYPES


# -- refusals by reason -----------------------------------------------------------------------
def test_each_refusal_reason(yard) -> None:
    check = verifier(yard, max_age_s=60.0, aged_types=AGED_TYPES)
    stranger = generate("stranger", "x")
    sign = Signer(yard)
    cases = []
    cases.append((to_message(release(1, NOW), FACTORY), Refusal.UNAUTHENTICATED))
    cases.append((Signer(stranger).message(release(2, NOW), FACTORY), Refusal.UNKNOWN_SOURCE))
    other_key = Signer(generate("yard", "stolen?"))
    cases.append((other_key.message(release(3, NOW), FACTORY), Refusal.UNKNOWN_KEY))
    forged = Signer(dataclasses.replace(stranger, source_id="yard", key_id="2026a"))
    cases.append((forged.message(release(4, NOW), FACTORY), Refusal.BAD_SIGNATURE))
    cases.append((sign.message(release(5, NOW - 61.0), FACTORY), Refusal.STALE))
    cases.append((sign.message(release(6, NOW + 6.0), FACTORY), Refusal.FUTURE))
    for msg, reason in cases:
        assert check.check(msg, RELEASE_TYPE, NOW).refusal is reason, reason
    assert check.summary() == {f"auth_refused.{r.value}": 1 for _, r in cases}


def test_sequences_replayed_out_of_order_gaps_and_restarts(yard) -> None:
    check = verifier(yard)
    sign = Signer(yard)
    msgs = [sign.message(release(n, NOW + n * 0.01), FACTORY) for n in range(1, 7)]
    first, second, third, _, _, sixth = msgs
    assert check.check(first, RELEASE_TYPE, NOW).accepted
    assert check.check(third, RELEASE_TYPE, NOW).missing == 1  # deletion: used, counted
    assert check.check(first, RELEASE_TYPE, NOW).refusal is Refusal.REPLAYED
    assert check.check(third, RELEASE_TYPE, NOW).refusal is Refusal.REPLAYED
    assert check.check(second, RELEASE_TYPE, NOW).refusal is Refusal.OUT_OF_ORDER
    assert check.check(sixth, RELEASE_TYPE, NOW).missing == 2
    # the source restarts its count: a used sequence, but a newer stamp
    restarted = sign.message(release(1, NOW + 1.0), FACTORY)
    assert check.check(restarted, RELEASE_TYPE, NOW + 1).accepted
    assert check.check(restarted, RELEASE_TYPE, NOW + 1).refusal is Refusal.REPLAYED
    assert check.summary() == {
        "auth_accepted": 4,
        "auth_refused.replayed": 3,
        "auth_refused.out_of_order": 1,
        "auth_sequence_gaps": 2,
        "auth_sequence_missing": 3,
        "auth_source_restarts": 1,
    }


def test_sequences_are_per_source_and_type(yard) -> None:
    other = generate("yard_2", "k")
    check = verifier(yard, other)
    for key in (yard, other):
        signer = Signer(key)
        for value in (VALUES[WIND_TYPE], VALUES[MEASUREMENT_TYPE]):
            msg = signer.message(value, FACTORY)
            assert msg.sequence == 1
            assert check.check(msg, msgtype := type_of(value), NOW).accepted, msgtype


def type_of(value) -> str:
    from hump_predictor.interface import msgtype_of

    return msgtype_of(value)


def test_refused_messages_never_move_the_sequence(yard) -> None:
    """A stranger that sends the next sequence number first takes nothing away."""
    check = verifier(yard)
    stranger = Signer(dataclasses.replace(generate("s", "s"), source_id="yard", key_id="2026a"))
    fake = stranger.message(release(10, NOW), FACTORY)
    assert check.check(fake, RELEASE_TYPE, NOW).refusal is Refusal.BAD_SIGNATURE
    assert check.check(Signer(yard).message(release(10, NOW), FACTORY), RELEASE_TYPE, NOW).accepted


def test_unauthenticated_mode_accepts_only_messages_without_a_code(yard) -> None:
    check = verifier(yard, require_authentication=False)
    assert check.check(to_message(release(1, NOW), FACTORY), RELEASE_TYPE, NOW).accepted
    forged = Signer(dataclasses.replace(generate("s", "s"), source_id="yard", key_id="2026a"))
    assert check.check(forged.message(release(2, NOW), FACTORY), RELEASE_TYPE, NOW).refusal is (
        Refusal.BAD_SIGNATURE
    )
    assert check.summary() == {"unauthenticated_accepted": 1, "auth_refused.bad_signature": 1}


def test_age_is_checked_for_events_only(yard) -> None:
    check = verifier(yard, max_age_s=60.0, aged_types=AGED_TYPES)
    old = dataclasses.replace(VALUES[OCCUPANCY_TYPE], stamp_s=NOW - 7200.0)
    assert check.check(Signer(yard).message(old, FACTORY), OCCUPANCY_TYPE, NOW).accepted
    no_limit = verifier(yard, max_age_s=0.0, aged_types=AGED_TYPES)
    old_release = Signer(yard).message(release(1, NOW - 86_400.0), FACTORY)
    assert no_limit.check(old_release, RELEASE_TYPE, NOW).accepted
