"""Parameter files for a node under test: the shipped defaults with overrides."""

from __future__ import annotations

from pathlib import Path

import yaml

DEFAULT_PARAMS = Path(__file__).resolve().parents[2] / "config" / "hump_predictor.yaml"
"""The parameter file the package ships (its declared defaults)."""


def write_params(path: Path, overrides: dict[str, object]) -> Path:
    """The default parameter file with dotted ``overrides`` applied; returns ``path``."""
    data = yaml.safe_load(DEFAULT_PARAMS.read_text())
    params = data["hump_predictor"]["ros__parameters"]
    for name, value in overrides.items():
        node = params
        *parents, leaf = name.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path.write_text(yaml.safe_dump(data))
    return path
