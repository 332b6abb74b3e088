"""The documented parameter file and the README table are generated, and never stale."""

from __future__ import annotations

import shutil
from pathlib import Path

import yaml

from hump_predictor.params.declarations import parameter_table
from hump_predictor.params.docs import BEGIN, END, main, parameters_yaml, readme_section

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "hump_predictor.yaml"
README = ROOT / "README.md"
FIX = "run `python -m hump_predictor.params.docs` and commit the result"


def test_the_parameter_file_is_the_generated_one() -> None:
    assert CONFIG.read_text(encoding="utf-8") == parameters_yaml(), FIX


def test_the_readme_table_is_the_generated_one() -> None:
    readme = README.read_text(encoding="utf-8")
    start, end = readme.index(BEGIN), readme.index(END) + len(END)
    assert readme[start:end] == readme_section(), FIX


def test_the_readme_table_has_a_row_per_parameter() -> None:
    rows = [line for line in readme_section().splitlines() if line.startswith("| `")]
    static = [n for n in parameter_table(()) if not n.startswith("calibration.<")]
    per_season = [n for n in parameter_table(("x",)) if n.startswith("calibration.x.")]
    assert len(rows) == len(static) + len(per_season)
    for name in static:
        assert any(row.startswith(f"| `{name}` |") for row in rows), name


def test_the_generated_yaml_reads_back_as_the_defaults() -> None:
    tree = yaml.safe_load(parameters_yaml(("winter", "monsoon")))["hump_predictor"]
    flat: dict[str, object] = {}

    def walk(node: dict[str, object], prefix: str) -> None:
        for key, value in node.items():
            if isinstance(value, dict):
                walk(value, f"{prefix}{key}.")
            else:
                flat[f"{prefix}{key}"] = value

    walk(tree["ros__parameters"], "")
    table = parameter_table(("winter", "monsoon"))
    assert flat == {name: spec.default for name, spec in table.items()}


def test_check_fails_on_a_stale_file_and_writing_fixes_it(tmp_path: Path) -> None:
    config, readme = tmp_path / "params.yaml", tmp_path / "README.md"
    shutil.copy(CONFIG, config)
    shutil.copy(README, readme)
    args = ["--yaml", str(config), "--readme", str(readme)]
    assert main([*args, "--check"]) == 0
    config.write_text(CONFIG.read_text().replace("gravity_mps2: 9.81", "gravity_mps2: 9.8"))
    row = "| `vehicle.kappa` | float |"  # a row of the generated table
    readme.write_text(README.read_text().replace(row, "| `kappa` | float |"))
    assert main([*args, "--check"]) == 1
    assert main(args) == 0
    assert main([*args, "--check"]) == 0
    assert config.read_text() == CONFIG.read_text()
    assert readme.read_text() == README.read_text()
