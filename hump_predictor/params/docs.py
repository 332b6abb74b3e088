"""The parameter documentation, generated from the declaration table.

Writes the documented ``config/hump_predictor.yaml`` (every key with its
meaning, unit, range, default and read-only flag, grouped with the group
comments of :data:`~hump_predictor.params.declarations.GROUPS`) and the
README's parameter table, between the markers ``<!-- parameters:begin -->``
and ``<!-- parameters:end -->``.  Run from the repository root::

    python -m hump_predictor.params.docs            # write both files
    python -m hump_predictor.params.docs --check    # exit 1 if either is stale
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from hump_predictor.params.declarations import (
    DEFAULT_SEASONS,
    FALLBACK_SEASON,
    GROUPS,
    ParameterSpec,
    ParameterValue,
    parameter_table,
    season_parameters,
)

BEGIN = "<!-- parameters:begin -->"
END = "<!-- parameters:end -->"
NODE_NAME = "hump_predictor"
README_DEFAULT_WIDTH = 60  # longer defaults are cut short in the README table
SEASON_PLACEHOLDER = "<season>"

YAML_HEADER = """\
# hump_predictor_node parameters: the embedded default yard.
#
# Every key: meaning [unit], accepted range, default, and whether it is read-only.
# Gradients and resistances are in per mille (18 means 18 permille, never 0.018);
# a value below 0.1 permille is refused as a probable ratio. Masses are in kg.
# A value out of range, of the wrong type or in the wrong unit makes the node
# refuse to start, naming the key.
#
# Generated from hump_predictor/params/declarations.py by
# `python -m hump_predictor.params.docs`: edit the table there, not this file.
"""

README_INTRO = """\
Declared once, in `hump_predictor/params/declarations.py`: each parameter has a type, a
default, a unit, a range (numbers) and a read-only flag (structural ones). The node's
parameter descriptors, the validation, the typed configuration the service reads
(`hump_predictor/params/config.py`), `config/hump_predictor.yaml` (the embedded default
yard) and this table all come from it; `python -m hump_predictor.params.docs` writes the
YAML and the table, and a test fails when either is stale. The per-season keys exist for
every season in `calibration.seasons`; the table shows them once, as `<season>`.
"""

README_OUTRO = f"""\
The `<season>` defaults are illustrative design-rule-like priors per season ({FALLBACK_SEASON}
shown, and taken by a season that has none of its own); replace them with your yard's
calibration.
"""


def value_text(value: ParameterValue) -> str:
    """A value as YAML and JSON write it: ``true``, ``9.81``, ``"summer"``, ``[3.5, 1.6]``."""
    return json.dumps(value)


def bound_text(bound: float) -> str:
    """A range bound: integers in full, other numbers in ``%g``."""
    return str(int(bound)) if float(bound).is_integer() else f"{bound:g}"


def range_text(spec: ParameterSpec) -> str:
    """``[low, high]``, or empty for a boolean or a string."""
    if spec.low is None or spec.high is None:
        return ""
    return f"[{bound_text(spec.low)}, {bound_text(spec.high)}]"


def yaml_comment(spec: ParameterSpec) -> str:
    """The documentation line of one key: meaning [unit], range, default, read-only."""
    parts = [spec.documentation]
    if spec.low is not None:
        parts.append(f"Range {range_text(spec)}")
    parts.append(f"Default {value_text(spec.default)}")
    if spec.read_only:
        parts.append("Read-only")
    return ". ".join(parts) + "."


def parameters_yaml(seasons: Sequence[str] = DEFAULT_SEASONS) -> str:
    """The documented parameter file of the defaults, for ``seasons``."""
    lines = [YAML_HEADER.rstrip("\n"), f"{NODE_NAME}:", "  ros__parameters:"]
    open_path: list[str] = []
    closed: set[tuple[str, ...]] = set()
    for spec in parameter_table(seasons).values():
        *groups, leaf = spec.name.split(".")
        common = 0
        while common < min(len(open_path), len(groups)) and open_path[common] == groups[common]:
            common += 1
        closed.update(tuple(open_path[: i + 1]) for i in range(common, len(open_path)))
        for depth in range(common, len(groups)):
            path = tuple(groups[: depth + 1])
            if path in closed:  # the YAML would hold the key twice
                raise ValueError(f"{spec.name}: group {'.'.join(path)} declared in two places")
            indent = " " * (4 + 2 * depth)
            if depth == 0 and groups[0] in GROUPS:
                lines.append("")
                lines.extend(f"{indent}# {text}" for text in GROUPS[groups[0]].splitlines())
            lines.append(f"{indent}{groups[depth]}:")
        open_path = groups
        indent = " " * (4 + 2 * len(groups))
        lines.append(f"{indent}# {yaml_comment(spec)}")
        lines.append(f"{indent}{leaf}: {value_text(spec.default)}")
    return "\n".join(lines) + "\n"


def _markdown(text: str) -> str:
    """Plain table text: ``<`` and ``>`` escaped (else taken for HTML), ``|`` too."""
    return text.replace("<", "&lt;").replace(">", "&gt;").replace("|", "\\|")


def _default_cell(value: ParameterValue) -> str:
    text = value_text(value)
    if len(text) > README_DEFAULT_WIDTH:
        text = f"{text[: README_DEFAULT_WIDTH - 3]}…]"
    return f"`{text}`"


def readme_table() -> str:
    """The README's parameter table: every parameter, the per-season ones once."""
    specs = [
        *(s for s in parameter_table(()).values()),
        *season_parameters(SEASON_PLACEHOLDER),
    ]
    rows = [
        "| parameter | type | default | unit | range | read-only | meaning |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for spec in specs:
        cells = (
            f"`{spec.name}`",
            str(spec.kind),
            _default_cell(spec.default),
            _markdown(spec.unit),
            range_text(spec),
            "yes" if spec.read_only else "",
            _markdown(spec.description),
        )
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"


def readme_section() -> str:
    """What goes between the README markers (markers included)."""
    return f"{BEGIN}\n{README_INTRO}\n{readme_table()}\n{README_OUTRO}{END}"


def with_readme_section(readme: str) -> str:
    """``readme`` with the text between its markers replaced by :func:`readme_section`."""
    start, end = readme.find(BEGIN), readme.find(END)
    if start < 0 or end < start:
        raise ValueError(f"the README has no {BEGIN} ... {END} section")
    return readme[:start] + readme_section() + readme[end + len(END) :]


def main(argv: Sequence[str] | None = None) -> int:
    """Write (or with ``--check``, compare) the parameter YAML and the README table."""
    parser = argparse.ArgumentParser(prog="python -m hump_predictor.params.docs")
    parser.add_argument("--yaml", type=Path, default=Path("config/hump_predictor.yaml"))
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    parser.add_argument("--check", action="store_true", help="exit 1 if a file is stale")
    args = parser.parse_args(argv)
    wanted = {
        args.yaml: parameters_yaml(),
        args.readme: with_readme_section(args.readme.read_text(encoding="utf-8")),
    }
    stale = [path for path, text in wanted.items() if path.read_text(encoding="utf-8") != text]
    if args.check:
        for path in stale:
            print(f"{path} is stale: run python -m hump_predictor.params.docs", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(wanted[path], encoding="utf-8")
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
