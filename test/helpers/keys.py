"""The test session's keys: a yard source (the test clients), the node, and a trusted-keys
file with both, made once per session in a private temporary folder.

test/conftest.py exports them (``$HUMP_PREDICTOR_SIGNING_KEY``,
``$HUMP_PREDICTOR_TRUSTED_KEYS``) so that every YardClient and tool signs and verifies, and
helpers/params.py gives every node under test its key files.
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hump_predictor.security.keys import write_keyring

YARD_SOURCE = "yard"
NODE_SOURCE = "hump_predictor"
KEY_ID = "test1"


@dataclass(frozen=True)
class Keyring:
    """Paths of one set of key files."""

    folder: Path
    yard_key: Path
    node_key: Path
    trusted: Path


def make_keyring(folder: Path, yard: str = YARD_SOURCE, node: str = NODE_SOURCE) -> Keyring:
    """A yard and a node key and the trusted-keys file of both, in ``folder``."""
    paths, trusted = write_keyring(folder, (yard, node), KEY_ID)
    return Keyring(folder, paths[yard], paths[node], trusted)


def session_keyring() -> Keyring:
    """The session's keyring (made on the first call)."""
    global _SESSION
    if _SESSION is None:
        folder = Path(tempfile.mkdtemp(prefix="hump_keys_"))  # mode 0700
        atexit.register(shutil.rmtree, folder, ignore_errors=True)
        _SESSION = make_keyring(folder)
    return _SESSION


_SESSION: Keyring | None = None
