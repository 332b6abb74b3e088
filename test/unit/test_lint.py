"""The static checks, so that `make test` and `make test-fast` run them: ruff (lint and
format, settings in ruff.toml), clang-format on the C loops (.clang-format), mypy (mypy.ini)
and the import contracts (.importlinter).

The contracts are also run on a copy of the package's skeleton with planted violations, so a
contract that stopped checking anything would fail here too.
"""

from __future__ import annotations

import configparser
import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "hump_predictor"
CONTRACTS = ROOT / ".importlinter"
LINT_IMPORTS = "import sys; from importlinter.cli import lint_imports_command as c; sys.exit(c())"


def run(args: list[str], cwd: Path = ROOT, **kw: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def require(module: str) -> None:
    """Fail if ``module`` is missing from .venv (make setup installs it); skip elsewhere."""
    if importlib.util.find_spec(module) is None:
        if Path(sys.prefix).resolve() == (ROOT / ".venv").resolve():
            pytest.fail(f"{module} is missing from .venv (requirements/dev.txt)")
        pytest.skip(f"{module} is not installed in this environment")


def test_ruff_check() -> None:
    require("ruff")
    proc = run(
        [sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", "."]
    )
    assert proc.returncode == 0, f"ruff check failed:\n{proc.stdout}\n{proc.stderr}"


def test_ruff_format() -> None:
    require("ruff")
    proc = run([sys.executable, "-m", "ruff", "format", "--no-cache", "--check", "."])
    assert proc.returncode == 0, f"ruff format --check failed:\n{proc.stdout}\n{proc.stderr}"


def test_clang_format() -> None:
    """The compiled loops' C source as clang-format lays it out (.clang-format)."""
    require("clang_format")
    tool = Path(sys.executable).with_name("clang-format")
    proc = run([str(tool), "--dry-run", "-Werror", str(PKG / "physics" / "_kernels.c")])
    assert proc.returncode == 0, f"clang-format --dry-run failed:\n{proc.stdout}\n{proc.stderr}"


def test_mypy() -> None:
    require("mypy")
    proc = run([sys.executable, "-m", "mypy"])  # files and strictness: mypy.ini
    assert proc.returncode == 0, f"mypy failed:\n{proc.stdout}\n{proc.stderr}"


# The rule: strict on these, not on the rest (ros/, cli/, ... talk to untyped ROS).
STRICT = ("checks.py", "physics", "uncertainty", "params", "service")
NOT_STRICT = ("interface.py", "bags", "ros", "cli")


def strictly_checked(root: Path, config: Path) -> set[str]:
    """The layers in which mypy, with ``config``, refuses an untyped function (as only
    --strict does), on a package under ``root`` with one such function per layer."""
    untyped = "def f(a):\n    return a\n"
    package = root / "hump_predictor"
    package.mkdir()
    (package / "__init__.py").write_text("")
    for layer in STRICT + NOT_STRICT:
        if layer.endswith(".py"):
            (package / layer).write_text(untyped)
        else:
            (package / layer).mkdir()
            (package / layer / "__init__.py").write_text("")
            (package / layer / "m.py").write_text(untyped)
    (root / "benchmarks").mkdir()  # the config's other files: here without a finding
    (root / "benchmarks" / "probe.py").write_text("")
    proc = run([sys.executable, "-m", "mypy", "--config-file", str(config)], root)
    return set(re.findall(r"^hump_predictor/(\w+(?:\.py)?)\S*: error", proc.stdout, re.M))


def test_mypy_is_strict_exactly_on_the_lower_layers(tmp_path: Path) -> None:
    require("mypy")
    assert strictly_checked(tmp_path, ROOT / "mypy.ini") == set(STRICT)


def lint_imports(cwd: Path, **kw: object) -> subprocess.CompletedProcess[str]:
    return run(
        [sys.executable, "-c", LINT_IMPORTS, "--no-cache", "--no-logo", str(CONTRACTS)],
        cwd=cwd,
        **kw,
    )


def test_import_contracts() -> None:
    require("importlinter")
    proc = lint_imports(ROOT)
    assert proc.returncode == 0, f"lint-imports failed:\n{proc.stdout}\n{proc.stderr}"


def contracts() -> configparser.ConfigParser:
    config = configparser.ConfigParser()
    config.read(CONTRACTS)
    return config


def test_every_subpackage_but_ros_and_cli_is_kept_from_ros() -> None:
    children = {
        p.stem
        for p in PKG.iterdir()
        if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()
    }
    sources = contracts()["importlinter:contract:rclpy"]["source_modules"].split()
    assert sorted(sources) == sorted(f"hump_predictor.{c}" for c in children - {"ros", "cli"})


# Planted in a copy of the package's skeleton (every module of hump_predictor/, empty): module
# -> source. Each breaks one contract; the last line of the cli is a lazy import of ros, which
# is allowed.
ROS_NODE = "import rclpy\n"
VIOLATIONS = {
    "physics/profile.py": "from hump_predictor.service import predictor\n",  # layers
    "bags/replay.py": "import hump_predictor.checks\nimport rclpy.node\n",  # rclpy
    "cli/main.py": "from std_msgs.msg import Header\n",  # cli
    "uncertainty/ensemble.py": "from hump_predictor.uncertainty import priors\n",  # acyclic
    "uncertainty/priors.py": "from hump_predictor.uncertainty import ensemble\n",
}
EXPECTED = {
    "layers": "hump_predictor.physics.profile -> hump_predictor.service.predictor",
    "rclpy": "hump_predictor.bags.replay -> rclpy",
    "cli": "hump_predictor.cli.main -> std_msgs",
    "acyclic": "No cycles are allowed in hump_predictor.uncertainty.",
}
LAZY_ROS = "\n\ndef live() -> None:\n    from hump_predictor.ros import node\n"


def skeleton(root: Path, planted: dict[str, str]) -> Path:
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(PKG).as_posix()
        target = root / "hump_predictor" / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(planted.get(rel, ""))
    node = root / "hump_predictor" / "ros" / "node.py"
    node.write_text(ROS_NODE)
    cli = root / "hump_predictor" / "cli" / "main.py"
    cli.write_text(cli.read_text() + LAZY_ROS)
    return root


def verdicts(output: str) -> dict[str, str]:
    """Contract id -> KEPT or BROKEN, from the summary lines of lint-imports."""
    config = contracts()
    names = {
        config[s]["name"]: s.rsplit(":", 1)[1]
        for s in config.sections()
        if s.startswith("importlinter:contract:")
    }
    found = {}
    for line in output.splitlines():
        m = re.fullmatch(r"(.+) (KEPT|BROKEN)", line.strip())
        if m and m.group(1) in names:
            found[names[m.group(1)]] = m.group(2)
    return found


def test_the_contracts_catch_planted_violations(tmp_path: Path) -> None:
    require("importlinter")
    assert set(VIOLATIONS) <= {p.relative_to(PKG).as_posix() for p in PKG.rglob("*.py")}
    clean_root = skeleton(tmp_path / "clean", {})
    bad_root = skeleton(tmp_path / "bad", VIOLATIONS)

    # PYTHONPATH: the skeleton is found before the installed package
    clean = lint_imports(clean_root, env={**os.environ, "PYTHONPATH": str(clean_root)})
    assert verdicts(clean.stdout) == dict.fromkeys(EXPECTED, "KEPT"), clean.stdout
    assert clean.returncode == 0

    bad = lint_imports(bad_root, env={**os.environ, "PYTHONPATH": str(bad_root)})
    assert verdicts(bad.stdout) == dict.fromkeys(EXPECTED, "BROKEN"), bad.stdout
    assert bad.returncode != 0
    report = bad.stdout.split("Broken contracts", 1)[1]
    for contract, chain in EXPECTED.items():
        assert chain in report, (contract, bad.stdout)


def test_test_modules_have_unique_names_across_tiers() -> None:
    """pytest imports the tiers' test modules by basename (no packages under test/): two
    of the same name in two tiers stop `make test` at collection."""
    names = [p.name for p in (ROOT / "test").rglob("test_*.py")]
    assert sorted({n for n in names if names.count(n) > 1}) == []
