"""A recorded day stays verifiable (issue 16): record an authenticated session, verify the
bag afterwards, and replay it live into a fresh authenticated node.

The yard client signs its wind and releases (the session's keys, helpers/keys.py); the node
verifies them and signs its envelopes; ``hump-predictor record`` keeps the CDR bytes, so the
authentication fields too, and checks the envelopes as a display does.  Afterwards
``hump-predictor keys verify`` checks every message of the bag, and ``hump-predictor replay
--fast`` sends the recorded inputs, still signed, to a new node that requires authentication
(with ``security.max_age_s: 0``, as for any replay of a past day): it accepts every one and
answers with the envelopes of the recorded session.
"""

from __future__ import annotations

import json
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

from helpers.command_line import cli_argv
from helpers.envelopes import assert_same_envelope
from helpers.keys import session_keyring
from helpers.params import write_params
from helpers.releases import release

SAMPLES = 400
RELEASES = (1, 2, 3, 4)
WIND = ((3.0, 0.0, 4.0), (3.5, 10.0, 5.0), (4.0, 350.0, 5.5))
ROLES = ("wind", "release", "measured_speed", "track_occupancy", "envelope")


def wait_for_line(log, text: str, proc: subprocess.Popen, timeout_s: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        log.seek(0)
        if text in log.read():
            return True
        time.sleep(0.05)
    return False


def security_values(client) -> dict[str, str]:
    return client.diagnostic_values().get("hump_predictor: security", {})


@pytest.fixture(scope="module")
def recorded(ros, tmp_path_factory: pytest.TempPathFactory):
    """The recorded session: (bag path, the envelopes the yard got, the recorder's output)."""
    from hump_predictor.interface import envelope_from_msg, to_message
    from hump_predictor.ros.client import NodeProcess, YardClient
    from hump_predictor.ros.messages import MESSAGES
    from hump_predictor.service.events import WindSample

    tmp = tmp_path_factory.mktemp("recorded")
    node = NodeProcess(write_params(tmp / "params.yaml", {"ensemble.samples": SAMPLES}))
    client = YardClient("yard")
    log = tempfile.TemporaryFile(mode="w+")
    recorder = None
    try:
        client.wait_for_node()
        recorder = subprocess.Popen(
            cli_argv("record", str(tmp / "day"), "--topics", *ROLES),
            stdout=log,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert wait_for_line(log, "recording", recorder), "the recorder did not start"
        assert client.spin_until(
            lambda: (
                client.release_pub.get_subscription_count() >= 2
                and client.wind_pub.get_subscription_count() >= 2
            ),
            30.0,
        )
        client.spin_for(1.0)  # the recorder's envelope reader matches the node too
        t0 = time.time() - 20.0  # a past stamp for every message (future: > 5 s ahead)
        for i, (speed, direction, gust) in enumerate(WIND):
            client.wind_pub.publish(
                to_message(WindSample(t0 + i, "anemometer_1", speed, direction, gust), MESSAGES)
            )
            client.spin_for(0.2)
        for n in RELEASES:
            client.release_pub.publish(to_message(release(n, t0 + 5.0 + n), MESSAGES))
            assert client.spin_until(
                lambda n=n: any(e.cut_id == f"C{n}" for e in client.envelopes)
            )
        client.spin_for(1.5)
        security = security_values(client)
        recorder.send_signal(signal.SIGINT)
        recorder.wait(timeout=30)
        log.seek(0)
        output = log.read()
        envelopes = [envelope_from_msg(e) for e in client.envelopes]
    finally:
        if recorder is not None and recorder.poll() is None:
            recorder.kill()
            recorder.wait()
        log.close()
        client.close()
        # stopped before the tests: a node still running would also refuse the replay (as
        # replayed), and its security diagnostics, under the same name, would mix with the
        # fresh node's
        node.stop()
    return {
        "bag": tmp / "day",
        "envelopes": envelopes,
        "record": (recorder.returncode, output),
        "security": security,
        "tmp": tmp,
    }


def test_the_recorder_checked_every_envelope(recorded) -> None:
    code, output = recorded["record"]
    assert code == 0 and "Traceback" not in output, output
    assert f"envelopes checked: auth_accepted {len(RELEASES)}" in output
    assert "auth_refused" not in output
    security = recorded["security"]
    assert security["auth_accepted"] == str(len(WIND) + len(RELEASES))


def test_a_recorded_day_verifies_message_by_message(recorded) -> None:
    from hump_predictor.bags.reader import verify_bag

    keyring = session_keyring()
    result = verify_bag(recorded["bag"], keyring.trusted)
    assert result.verified and result.refused == 0
    assert result.by_topic == {
        "/envelope": {"auth_accepted": len(RELEASES)},
        "/release": {"auth_accepted": len(RELEASES)},
        "/wind": {"auth_accepted": len(WIND)},
    }
    out = subprocess.run(
        cli_argv("keys", "verify", str(recorded["bag"]), "--trusted", str(keyring.trusted)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    total = len(WIND) + 2 * len(RELEASES)
    assert f"{total} messages, 0 refused: every message verified" in out.stdout


def test_a_recorded_day_does_not_verify_with_other_keys(recorded, tmp_path: Path) -> None:
    """The check can fail: trusted keys without the yard source refuse its messages."""
    from hump_predictor.bags.reader import verify_bag
    from hump_predictor.security.keys import load_trusted_keys, write_trusted_keys

    keyring = session_keyring()
    node_only = write_trusted_keys(
        tmp_path / "node_only.json", load_trusted_keys(keyring.trusted).retire("yard", "test1")
    )
    result = verify_bag(recorded["bag"], node_only)
    assert not result.verified
    assert result.refused == len(WIND) + len(RELEASES)
    assert result.by_topic["/release"] == {"auth_refused.unknown_source": len(RELEASES)}
    assert result.by_topic["/envelope"] == {"auth_accepted": len(RELEASES)}
    out = subprocess.run(
        cli_argv("keys", "verify", str(recorded["bag"]), "--trusted", str(node_only)),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 1 and "NOT VERIFIED" in out.stdout


def test_a_recorded_day_replays_verified_to_a_fresh_node(recorded) -> None:
    from hump_predictor.interface import envelope_from_msg
    from hump_predictor.ros.client import NodeProcess, YardClient

    tmp = recorded["tmp"]
    params = write_params(
        tmp / "replay_params.yaml",
        {"ensemble.samples": SAMPLES, "security.max_age_s": 0.0, "release.max_age_s": 0.0},
    )
    node = NodeProcess(params)
    client = YardClient("replay_observer")
    try:
        client.wait_for_node()
        replay = subprocess.run(
            cli_argv("replay", str(recorded["bag"]), "--fast"),
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert replay.returncode == 0, replay.stderr
        assert client.spin_until(lambda: len(client.envelopes) >= len(RELEASES), 30.0)
        client.spin_for(1.5)
        security = security_values(client)
    finally:
        client.close()
        code, output = node.stop()
    assert code == 0 and "Traceback" not in output, output
    assert security["auth_accepted"] == str(len(WIND) + len(RELEASES)), json.dumps(security)
    assert not any(v != "0" for k, v in security.items() if k.startswith("auth_refused."))
    got = [envelope_from_msg(e) for e in client.envelopes]
    assert len(got) == len(recorded["envelopes"])
    for a, b in zip(got, recorded["envelopes"], strict=True):
        assert_same_envelope(a, b)
