"""Key files: a private signing key per source, a trusted-keys file per receiver.

- A *signing key file* holds one source's Ed25519 private key with its source id and key id.
  Like ssh with a private key, nothing loads it while its group or others may read or write
  it (mode & 0o077 must be 0).
- A *trusted-keys file* holds the public keys a receiver accepts, by source id and key id,
  at most :data:`MAX_KEYS_PER_SOURCE` per source (a rotation's old and new key).  Public
  keys may be read by anyone, but whoever may write the file may add a key: nothing loads it
  while its group or others may write it (mode & 0o022 must be 0), as ssh's StrictModes
  treats authorized_keys.

Both are small JSON documents; keys are base64 of their 32 raw bytes.
"""

from __future__ import annotations

import base64
import binascii
import hashlib
import json
import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

from cryptography.hazmat.primitives import serialization
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PrivateKey, Ed25519PublicKey

from hump_predictor.checks import InputError

SIGNING_FORMAT = "hump_predictor signing key 1"
TRUSTED_FORMAT = "hump_predictor trusted keys 1"
MAX_KEYS_PER_SOURCE = 2
"""Key ids valid at once per source: the current one and, during a rotation, the next."""
PRIVATE_MODE_MASK = 0o077
TRUSTED_MODE_MASK = 0o022
MAX_ID_LENGTH = 64
"""Longest source id or key id [characters]."""


@dataclass(frozen=True)
class SigningKey:
    """One source's private key.

    Attributes
    ----------
    source_id, key_id : str
    private_key : Ed25519PrivateKey
    """

    source_id: str
    key_id: str
    private_key: Ed25519PrivateKey

    @property
    def public_bytes(self) -> bytes:
        """The 32 raw bytes of the public key."""
        return raw_public(self.private_key.public_key())


@dataclass(frozen=True)
class TrustedKeys:
    """The public keys a receiver accepts: source id -> key id -> key."""

    sources: Mapping[str, Mapping[str, Ed25519PublicKey]]

    def add(self, source_id: str, key_id: str, public: bytes) -> TrustedKeys:
        """A copy with one more key; refuses a third key id for a source."""
        _check_id("source_id", source_id)
        _check_id("key_id", key_id)
        keys = dict(self.sources.get(source_id, {}))
        keys[key_id] = _public_key(public, f"{source_id}/{key_id}")
        if len(keys) > MAX_KEYS_PER_SOURCE:
            raise InputError(
                f"keys of source {source_id!r}",
                sorted(keys),
                "-",
                f"at most {MAX_KEYS_PER_SOURCE} key ids (retire the old key first)",
            )
        return TrustedKeys(MappingProxyType({**self.sources, source_id: MappingProxyType(keys)}))

    def retire(self, source_id: str, key_id: str) -> TrustedKeys:
        """A copy without one key (and without the source once it has none)."""
        keys = dict(self.sources.get(source_id, {}))
        if keys.pop(key_id, None) is None:
            raise InputError("key", f"{source_id}/{key_id}", "-", "a key of the file")
        others = {s: k for s, k in self.sources.items() if s != source_id}
        return TrustedKeys(MappingProxyType({**others, **({source_id: keys} if keys else {})}))


NO_KEYS = TrustedKeys(MappingProxyType({}))


def fingerprint(public: bytes) -> str:
    """A short fingerprint of a raw public key: SHA-256, first 8 bytes, hex."""
    return hashlib.sha256(public).hexdigest()[:16]


def generate(source_id: str, key_id: str) -> SigningKey:
    """A new signing key for ``source_id`` under ``key_id``."""
    _check_id("source_id", source_id)
    _check_id("key_id", key_id)
    return SigningKey(source_id, key_id, Ed25519PrivateKey.generate())


def write_signing_key(path: str | Path, key: SigningKey) -> Path:
    """Write ``key`` to a new file readable by its owner only (mode 0600); never overwrites."""
    raw = key.private_key.private_bytes(
        serialization.Encoding.Raw,
        serialization.PrivateFormat.Raw,
        serialization.NoEncryption(),
    )
    doc = {
        "format": SIGNING_FORMAT,
        "source_id": key.source_id,
        "key_id": key.key_id,
        "private_key": base64.b64encode(raw).decode(),
        "public_key": base64.b64encode(key.public_bytes).decode(),
    }
    path = Path(path)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    return path


def write_trusted_keys(path: str | Path, keys: TrustedKeys) -> Path:
    """Write (replace) a trusted-keys file, mode 0644, atomically."""
    doc = {
        "format": TRUSTED_FORMAT,
        "sources": {
            source: {
                kid: base64.b64encode(raw_public(k)).decode() for kid, k in sorted(ks.items())
            }
            for source, ks in sorted(keys.sources.items())
        },
    }
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    with os.fdopen(fd, "w") as f:
        json.dump(doc, f, indent=2)
        f.write("\n")
    os.chmod(tmp, 0o644)  # whatever the umask
    os.replace(tmp, path)
    return path


def check_mode(path: str | Path, private: bool) -> None:
    """Refuse a key file that others may read (a private key) or write (either kind).

    Raises InputError naming the file, its mode and the mode expected.
    """
    mode = stat.S_IMODE(os.stat(path).st_mode)
    mask = PRIVATE_MODE_MASK if private else TRUSTED_MODE_MASK
    if mode & mask:
        expected = (
            "a private key readable and writable by its owner only, as ssh requires "
            f"(chmod 600 {path})"
            if private
            else f"a key file that only its owner may write (chmod 644 {path})"
        )
        raise InputError(str(path), f"mode {mode:04o}", "-", expected)


def load_signing_key(path: str | Path) -> SigningKey:
    """Read a signing key file after :func:`check_mode`; raises InputError naming the file."""
    doc = _load(path, private=True, kind=SIGNING_FORMAT)
    source_id, key_id = doc.get("source_id"), doc.get("key_id")
    _check_id(f"{path}: source_id", source_id)
    _check_id(f"{path}: key_id", key_id)
    raw = _b64(path, "private_key", doc.get("private_key"))
    if len(raw) != 32:
        raise InputError(f"{path}: private_key", f"{len(raw)} bytes", "-", "32 bytes")
    return SigningKey(str(source_id), str(key_id), Ed25519PrivateKey.from_private_bytes(raw))


def load_trusted_keys(path: str | Path) -> TrustedKeys:
    """Read a trusted-keys file after :func:`check_mode`; raises InputError naming the file."""
    doc = _load(path, private=False, kind=TRUSTED_FORMAT)
    sources = doc.get("sources")
    if not isinstance(sources, dict):
        raise InputError(f"{path}: sources", sources, "-", "a mapping source id -> key id -> key")
    keys = NO_KEYS
    for source_id, by_id in sources.items():
        if not isinstance(by_id, dict):
            raise InputError(f"{path}: sources.{source_id}", by_id, "-", "key id -> key")
        for key_id, text in by_id.items():
            raw = _b64(path, f"{source_id}.{key_id}", text)
            if len(raw) != 32:
                raise InputError(f"{path}: {source_id}.{key_id}", f"{len(raw)} bytes", "-", "32")
            keys = keys.add(source_id, key_id, raw)
    return keys


def _load(path: str | Path, private: bool, kind: str) -> dict:
    try:
        check_mode(path, private)
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except InputError:
        raise
    except (OSError, ValueError) as err:
        raise InputError(
            str(path), type(err).__name__, "-", f"a readable {kind} file ({err})"
        ) from None
    if not isinstance(doc, dict) or doc.get("format") != kind:
        got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise InputError(f"{path}: format", got, "-", repr(kind))
    return doc


def _b64(path: str | Path, field: str, text: object) -> bytes:
    try:
        return base64.b64decode(str(text), validate=True)
    except (binascii.Error, ValueError):
        raise InputError(f"{path}: {field}", text, "-", "base64 of a raw key") from None


def _check_id(field: str, value: object) -> None:
    if (
        not isinstance(value, str)
        or not 0 < len(value) <= MAX_ID_LENGTH
        or not value.isprintable()
    ):
        raise InputError(field, value, "-", f"a printable id of 1 to {MAX_ID_LENGTH} characters")


def _public_key(raw: bytes, name: str) -> Ed25519PublicKey:
    if len(raw) != 32:
        raise InputError(f"public key {name}", f"{len(raw)} bytes", "-", "32 bytes")
    return Ed25519PublicKey.from_public_bytes(raw)


def raw_public(key: Ed25519PublicKey) -> bytes:
    """The 32 raw bytes of a public key."""
    return key.public_bytes(serialization.Encoding.Raw, serialization.PublicFormat.Raw)


def write_keyring(
    folder: str | Path, sources: tuple[str, ...], key_id: str
) -> tuple[dict[str, Path], Path]:
    """A new signing key per source in ``folder`` (``<source>.key``) and the trusted-keys
    file of all of them (``trusted_keys.json``): the demo's and the tests' keys.

    Returns
    -------
    (dict of str to Path, Path)
        Source id -> its signing key file; the trusted-keys file.
    """
    folder = Path(folder)
    keys, paths = NO_KEYS, {}
    for source in sources:
        key = generate(source, key_id)
        paths[source] = write_signing_key(folder / f"{source}.key", key)
        keys = keys.add(source, key_id, key.public_bytes)
    return paths, write_trusted_keys(folder / "trusted_keys.json", keys)
