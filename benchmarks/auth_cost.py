"""Cost of authenticating one message: Ed25519 vs HMAC-SHA256, sign and verify [us/message].

Both schemes sign the same canonical encoding (hump_predictor.security.canonical) of real
messages: a release and the envelope the predictor makes for it (the largest message).  The
figures are the median of 7 repeats of N operations each, printed side by side; the encoding
itself is timed on its own, as both schemes pay it.

``--node``: then release -> envelope latency of hump_predictor_node over DDS (default yard,
10,000 samples, one release at a time, each to the next track), with authentication (the
client signs, the node verifies and signs, the client verifies) and without (the explicit
unauthenticated mode), in alternating runs, p50/p99 printed side by side.

Run: .venv/bin/python benchmarks/auth_cost.py [--n 2000] [--node [--releases 60 --runs 2]]
"""

from __future__ import annotations

import argparse
import hashlib
import hmac
import operator
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey

from hump_predictor.bags.typestore import message_factory
from hump_predictor.interface import ENVELOPE_TYPE, RELEASE_TYPE, to_message
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.security.canonical import canonical_bytes
from hump_predictor.security.checks import Signer, Verifier
from hump_predictor.security.endpoints import SIGNING_KEY_ENV, TRUSTED_KEYS_ENV
from hump_predictor.security.keys import NO_KEYS, generate
from hump_predictor.service.events import Release, WindSample
from hump_predictor.service.predictor import Predictor

NOW = 1_797_000_000.0


def release(sequence: int, stamp_s: float) -> Release:
    """A loaded one-wagon cut of 68 t released at 0.8 m/s to track 3 of the default yard."""
    return Release(
        stamp_s, f"C{sequence}", sequence, 0.8, 68_000.0, 1, Loading.LOADED, destination_track="3"
    )


def _hmac_tag(secret: bytes, data: bytes) -> bytes:
    return hmac.new(secret, data, hashlib.sha256).digest()


def _hmac_check(secret: bytes, data: bytes, tag: bytes) -> bool:
    return hmac.compare_digest(_hmac_tag(secret, data), tag)


def per_call_us(fn: Callable[[], object], n: int) -> float:
    """Median over 7 repeats of the mean time of one call [us]."""
    runs = []
    for _ in range(7):
        start = time.perf_counter()
        for _ in range(n):
            fn()
        runs.append((time.perf_counter() - start) / n * 1e6)
    return statistics.median(runs)


def node_latency_ms(authenticated: bool, releases: int, folder: Path) -> np.ndarray:
    """Release -> envelope latencies [ms] of one node run, ``releases`` one at a time."""
    import rclpy

    from hump_predictor.ros.client import NodeProcess
    from hump_predictor.ros.messages import MESSAGES

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "test"))
    from helpers.keys import session_keyring
    from helpers.params import write_params
    from helpers.probe import ReleaseProbe

    keyring = session_keyring()
    keys = (str(keyring.yard_key), str(keyring.trusted)) if authenticated else ("", "")
    os.environ[SIGNING_KEY_ENV], os.environ[TRUSTED_KEYS_ENV] = keys  # read by the probe
    overrides: dict[str, object] = (
        {}
        if authenticated
        else {
            "security.require_authentication": False,
            "security.trusted_keys_file": "",
            "security.signing_key_file": "",
        }
    )
    params = write_params(folder / f"params_{authenticated}.yaml", overrides)
    rclpy.init()
    node = NodeProcess(params)
    probe = ReleaseProbe("auth_cost_probe")
    client = probe.client
    try:
        client.wait_for_node()
        start = time.time() - 30
        for i in range(30):  # a measured wind, as in node_load.py
            client.wind_pub.publish(
                to_message(WindSample(start + i, "a", 4.0, 30.0, 7.0), MESSAGES)
            )
        client.spin_for(1.0)
        cuts = []
        for _ in range(releases):
            cuts.append(probe.release())
            client.spin_until(partial(operator.contains, probe.got, cuts[-1]), 10.0)
            client.spin_for(0.02)
        refused = (
            0 if client.verifier is None else len(client.refused_envelopes)
        )  # a display refusing the node's own envelopes would be a bug
        if refused:
            raise RuntimeError(f"{refused} envelopes refused by the probe")
        return probe.latencies_ms(cuts)
    finally:
        client.close()
        node.stop()
        rclpy.try_shutdown()


def node_comparison(releases: int, runs: int) -> None:
    """Alternating runs without and with authentication; p50/p99 side by side."""
    got: dict[bool, list[np.ndarray]] = {False: [], True: []}
    with tempfile.TemporaryDirectory() as folder:
        for _ in range(runs):
            for authenticated in (False, True):
                got[authenticated].append(node_latency_ms(authenticated, releases, Path(folder)))
    print(f"release -> envelope over DDS, default yard, 10,000 samples, {runs} x {releases}")
    print(f"{'':<16} {'n':>5} {'p50 [ms]':>9} {'p99 [ms]':>9} {'max [ms]':>9}")
    for authenticated in (False, True):
        lat = np.concatenate(got[authenticated])
        name = "authenticated" if authenticated else "unauthenticated"
        print(
            f"{name:<16} {lat.size:>5} {np.percentile(lat, 50):>9.1f} "
            f"{np.percentile(lat, 99):>9.1f} {lat.max():>9.1f}"
        )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="operations per repeat")
    parser.add_argument("--node", action="store_true", help="also the node's p99, with/without")
    parser.add_argument("--releases", type=int, default=60, help="--node: releases per run")
    parser.add_argument("--runs", type=int, default=2, help="--node: runs per mode")
    args = parser.parse_args()
    n = args.n
    factory = message_factory()
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": 1000})
    envelope = Predictor(config, NOW).on_release(release(1, NOW), NOW).envelope
    assert envelope is not None
    key = generate("yard", "k")
    secret = os.urandom(32)
    private: Ed25519PrivateKey = key.private_key
    public = private.public_key()
    print(
        f"{'message':<10} {'bytes':>6} {'encode':>8} {'Ed25519 sign':>13} "
        f"{'Ed25519 verify':>15} {'HMAC sign':>10} {'HMAC verify':>12}   [us/message]"
    )
    for name, msgtype, value in (
        ("release", RELEASE_TYPE, release(1, NOW)),
        ("envelope", ENVELOPE_TYPE, envelope),
    ):
        msg = Signer(key).message(value, factory)
        data = canonical_bytes(msg, msgtype)
        signature = private.sign(data)
        tag = hmac.new(secret, data, hashlib.sha256).digest()
        encode = per_call_us(partial(canonical_bytes, msg, msgtype), n)
        ed_sign = per_call_us(partial(private.sign, data), n)
        ed_verify = per_call_us(partial(public.verify, signature, data), n)
        hm_sign = per_call_us(partial(_hmac_tag, secret, data), n)
        hm_verify = per_call_us(partial(_hmac_check, secret, data, tag), n)
        print(
            f"{name:<10} {len(data):>6} {encode:>8.1f} {ed_sign:>13.1f} {ed_verify:>15.1f} "
            f"{hm_sign:>10.1f} {hm_verify:>12.1f}"
        )
    # the whole check as the node runs it: encoding, verification, freshness, sequence
    trusted = NO_KEYS.add("yard", "k", key.public_bytes)
    signer = Signer(key)
    msgs = [signer.message(release(i, NOW), factory) for i in range(1, n * 7 + 1)]
    check = Verifier(trusted)
    it = iter(msgs)
    full = per_call_us(lambda: check.check(next(it), RELEASE_TYPE, NOW), n)
    predict = per_call_us(
        lambda: Predictor(config, NOW).on_release(release(1, NOW), NOW), max(n // 200, 3)
    )
    print(
        f"Verifier.check of a release (all checks): {full:.1f} us; "
        f"one prediction ({config.ensemble.samples} samples): {predict:.0f} us"
    )
    if args.node:
        node_comparison(args.releases, args.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
