"""``hump-predictor keys``: make, list, trust and retire the keys of authenticated messages.

- ``keys new SOURCE KEY_ID --out FILE [--trust FILE ...]``: a new Ed25519 signing key for a
  source, written to FILE (mode 600, never overwritten); its public key is added to each
  trusted-keys file named (created if missing, mode 644).
- ``keys trust FILE --key KEYFILE``: add the public key of a signing key file to a
  trusted-keys file (on the machine that holds the private key, then copy the trusted-keys
  file; the private key never leaves its source).
- ``keys retire FILE SOURCE KEY_ID``: remove a key from a trusted-keys file (end of a
  rotation, or a compromised key).
- ``keys list FILE ...``: the sources, key ids and fingerprints of key files, with each
  file's mode and whether the node would load it.
- ``keys verify BAG --trusted FILE``: check the authentication of every message of a recorded
  bag (a recorded day stays verifiable); exit status 1 if any message does not verify.

Rotation (two key ids valid at once): ``keys new yard 2026b --out yard_2026b.key --trust
trusted_keys.json``; restart the receivers (the node reads its key files at start-up); switch
the source to the new key; ``keys retire trusted_keys.json yard 2026a``; restart the
receivers again.
"""

from __future__ import annotations

import argparse
import os
import stat
from pathlib import Path

from hump_predictor.checks import InputError
from hump_predictor.security.keys import (
    NO_KEYS,
    SIGNING_FORMAT,
    TrustedKeys,
    check_mode,
    fingerprint,
    generate,
    load_signing_key,
    load_trusted_keys,
    raw_public,
    write_signing_key,
    write_trusted_keys,
)

EXIT_NOT_VERIFIED = 1
"""Exit status of ``keys verify`` when a message does not verify."""


def _trusted_or_empty(path: Path) -> TrustedKeys:
    return load_trusted_keys(path) if path.exists() else NO_KEYS


def _new(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.exists():
        raise InputError("--out", str(out), "-", "a new file (keys are never overwritten)")
    key = generate(args.source, args.key_id)
    trusted = [
        (Path(t), _trusted_or_empty(Path(t)).add(args.source, args.key_id, key.public_bytes))
        for t in args.trust
    ]  # every trusted-keys file checked before anything is written
    write_signing_key(out, key)
    print(f"wrote {out} (mode 600): {key.source_id}/{key.key_id} {fingerprint(key.public_bytes)}")
    for path, keys in trusted:
        write_trusted_keys(path, keys)
        print(f"trusted {key.source_id}/{key.key_id} in {path}")
    return 0


def _trust(args: argparse.Namespace) -> int:
    key = load_signing_key(args.key)
    path = Path(args.file)
    write_trusted_keys(
        path, _trusted_or_empty(path).add(key.source_id, key.key_id, key.public_bytes)
    )
    print(f"trusted {key.source_id}/{key.key_id} {fingerprint(key.public_bytes)} in {path}")
    return 0


def _retire(args: argparse.Namespace) -> int:
    path = Path(args.file)
    write_trusted_keys(path, load_trusted_keys(path).retire(args.source, args.key_id))
    print(f"retired {args.source}/{args.key_id} from {path}")
    return 0


def _list(args: argparse.Namespace) -> int:
    for name in args.files:
        path = Path(name)
        mode = stat.S_IMODE(os.stat(path).st_mode)
        private = SIGNING_FORMAT in path.read_text(encoding="utf-8", errors="replace")[:200]
        try:
            check_mode(path, private)
            verdict = "ok"
        except InputError as err:
            verdict = f"REFUSED: {err.expected}"
        print(
            f"{path} ({'signing key' if private else 'trusted keys'}, mode {mode:04o}: {verdict})"
        )
        if verdict != "ok":
            continue
        if private:
            key = load_signing_key(path)
            print(f"  {key.source_id}/{key.key_id} {fingerprint(key.public_bytes)}")
        else:
            for source, keys in sorted(load_trusted_keys(path).sources.items()):
                for key_id, public in sorted(keys.items()):
                    print(f"  {source}/{key_id} {fingerprint(raw_public(public))}")
    return 0


def _verify(args: argparse.Namespace) -> int:
    from hump_predictor.bags.reader import verify_bag

    result = verify_bag(args.bag, args.trusted, args.topics)
    for topic, counts in result.by_topic.items():
        print(f"{topic}: " + ", ".join(f"{k} {v}" for k, v in counts.items()))
    verdict = "every message verified" if result.verified else "NOT VERIFIED"
    print(f"{args.bag}: {result.messages} messages, {result.refused} refused: {verdict}")
    return 0 if result.verified else EXIT_NOT_VERIFIED


def add_keys(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``keys``."""
    p = sub.add_parser("keys", help="make, list, trust and retire message-authentication keys")
    cmd = p.add_subparsers(dest="keys_command", required=True)
    new = cmd.add_parser("new", help="a new signing key for a source")
    new.add_argument("source", help="source id (as the receivers' trusted-keys files name it)")
    new.add_argument("key_id", help="key id, e.g. the year and a letter: 2026a")
    new.add_argument("--out", required=True, help="signing key file to create (mode 600)")
    new.add_argument(
        "--trust", action="append", default=[], help="trusted-keys file to add the public key to"
    )
    new.set_defaults(func=_new)
    trust = cmd.add_parser("trust", help="add a signing key's public key to a trusted-keys file")
    trust.add_argument("file", help="trusted-keys file (created if missing)")
    trust.add_argument("--key", required=True, help="the signing key file")
    trust.set_defaults(func=_trust)
    retire = cmd.add_parser("retire", help="remove a key from a trusted-keys file")
    retire.add_argument("file")
    retire.add_argument("source")
    retire.add_argument("key_id")
    retire.set_defaults(func=_retire)
    show = cmd.add_parser("list", help="sources, key ids, fingerprints and modes of key files")
    show.add_argument("files", nargs="+")
    show.set_defaults(func=_list)
    verify = cmd.add_parser("verify", help="verify every message of a recorded bag")
    verify.add_argument("bag", help="bag directory (hump-predictor record)")
    verify.add_argument("--trusted", required=True, help="trusted-keys file")
    verify.add_argument("--topics", nargs="+", default=None, help="topics (default: all)")
    verify.set_defaults(func=_verify)
