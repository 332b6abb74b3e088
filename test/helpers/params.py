"""Parameter files for a node under test: the shipped defaults with overrides."""

from __future__ import annotations

from pathlib import Path

import yaml

from helpers.keys import session_keyring

DEFAULT_PARAMS = Path(__file__).resolve().parents[2] / "config" / "hump_predictor.yaml"
"""The parameter file the package ships (its declared defaults)."""


def write_params(path: Path, overrides: dict[str, object]) -> Path:
    """The default parameter file with the session's key files (helpers/keys.py) and dotted
    ``overrides`` applied; returns ``path``."""
    data = yaml.safe_load(DEFAULT_PARAMS.read_text())
    params = data["hump_predictor"]["ros__parameters"]
    keyring = session_keyring()
    keyed = {
        "security.trusted_keys_file": str(keyring.trusted),
        "security.signing_key_file": str(keyring.node_key),
    }
    for name, value in {**keyed, **overrides}.items():
        node = params
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump(data))
    return path
