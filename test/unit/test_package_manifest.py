"""The two ROS package manifests: valid format 3, right build types, dependencies cover imports.

Also checks the .msg files document a unit for every numeric field, and that setup.py
installs what ament_python needs.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[2]
MSG_PKG = ROOT / "msg_defs"
CORE_DIR = ROOT / "hump_predictor"
TEST_DIR = ROOT / "test"

# Python import name -> rosdep key that provides it. An import of a third-party module
# not listed here fails test_dependencies_cover_imports: add it here AND to package.xml.
IMPORT_TO_ROSDEP = {
    # ROS packages (the rosdep key is the package name)
    "rclpy": "rclpy",
    "std_msgs": "std_msgs",
    "diagnostic_msgs": "diagnostic_msgs",
    "builtin_interfaces": "builtin_interfaces",
    "geometry_msgs": "geometry_msgs",
    "lifecycle_msgs": "lifecycle_msgs",
    "rcl_interfaces": "rcl_interfaces",
    "hump_predictor_msgs": "hump_predictor_msgs",
    "ament_index_python": "ament_index_python",
    # Python libraries (rosdep keys from rosdistro's python.yaml)
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "rosbags": "python3-rosbags-pip",
    "catkin_pkg": "python3-catkin-pkg",
    "setuptools": "python3-setuptools",
    "cryptography": "python3-cryptography",
    "uvicorn": "python3-uvicorn",
    "websockets": "python3-websockets",
}

# Imports that rosdistro's rosdep/python.yaml has no key for (checked 2026-12: no dask,
# distributed, starlette or playwright entry, not even a -pip one). They come from the pinned
# requirements/dev.txt; package.xml names them in a comment and setup.py's extras_require
# declares them, so a colcon/rosdep user knows to pip-install them.
PIP_ONLY = {"dask", "distributed", "starlette", "playwright"}

# Our own top-level packages/modules, never dependencies.
OWN = (
    {"hump_predictor"}
    | {
        p.stem if p.is_file() else p.name
        for p in TEST_DIR.iterdir()
        if p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists())
    }
    | {p.stem for p in (TEST_DIR / "helpers").glob("*.py")}
    # a tier's own helper modules (test/browser/pages.py), imported by its tests by name
    | {p.stem for p in TEST_DIR.glob("*/*.py") if not p.stem.startswith(("test_", "conftest"))}
)


def _parse(path: Path):
    pkg = parse_package(str(path))
    pkg.evaluate_conditions({"ROS_VERSION": "2", "ROS_PYTHON_VERSION": "3"})
    return pkg


def _names(deps) -> set[str]:
    return {d.name for d in deps if d.evaluated_condition is not False}


def _build_type(pkg) -> str:
    types = [e.content for e in pkg.exports if e.tagname == "build_type"]
    assert len(types) == 1, f"{pkg.name}: exactly one <build_type> export expected"
    return types[0]


@pytest.fixture(scope="module")
def main_pkg():
    return _parse(ROOT / "package.xml")


@pytest.fixture(scope="module")
def msg_pkg():
    return _parse(MSG_PKG / "package.xml")


def test_main_package_manifest(main_pkg):
    assert main_pkg.name == "hump_predictor"
    assert main_pkg.package_format == 3
    assert _build_type(main_pkg) == "ament_python"
    run = _names(main_pkg.exec_depends)
    for dep in (
        "rclpy",
        "std_msgs",
        "diagnostic_msgs",
        "hump_predictor_msgs",
        "python3-numpy",
        "python3-scipy",
        "python3-yaml",
        "python3-matplotlib",
    ):
        assert dep in run, f"package.xml: {dep} must be an exec dependency"
    tests = _names(main_pkg.test_depends)
    for dep in ("python3-pytest", "python3-hypothesis"):
        assert dep in tests, f"package.xml: {dep} must be a test dependency"
    # colcon must build the interface package first.
    assert "hump_predictor_msgs" in _names(main_pkg.build_depends)


def test_msg_package_manifest(msg_pkg):
    assert msg_pkg.name == "hump_predictor_msgs"
    assert msg_pkg.package_format == 3
    assert _build_type(msg_pkg) == "ament_cmake"
    assert {"ament_cmake", "rosidl_default_generators"} <= _names(msg_pkg.buildtool_depends)
    assert "std_msgs" in _names(msg_pkg.build_depends)
    assert "std_msgs" in _names(msg_pkg.exec_depends)
    assert "rosidl_default_runtime" in _names(msg_pkg.exec_depends)
    assert [g.name for g in msg_pkg.member_of_groups] == ["rosidl_interface_packages"]


def test_versions_agree(main_pkg, msg_pkg):
    setup_py = (ROOT / "setup.py").read_text()
    m = re.search(r'\bversion\s*=\s*"([^"]+)"', setup_py)
    assert m, "setup.py: version=... not found"
    assert m.group(1) == main_pkg.version
    assert msg_pkg.version == main_pkg.version
    init = ast.parse((CORE_DIR / "__init__.py").read_text())
    versions = [
        node.value.value
        for node in init.body
        if isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "__version__" for t in node.targets)
        and isinstance(node.value, ast.Constant)
    ]
    assert versions == [main_pkg.version], "hump_predictor.__version__ must match package.xml"


def test_cmake_lists_generates_every_msg():
    cmake = (MSG_PKG / "CMakeLists.txt").read_text()
    assert "project(hump_predictor_msgs)" in cmake
    assert re.search(r"rosidl_generate_interfaces\(.*DEPENDENCIES std_msgs", cmake, re.S)
    listed = set(re.findall(r'"(msg/\w+\.msg)"', cmake))
    on_disk = {f"msg/{p.name}" for p in (MSG_PKG / "msg").glob("*.msg")}
    assert listed == on_disk
    assert len(on_disk) == 5  # the four of issue 1 and TrackOccupancy (issue 12)


def test_setup_py_installs_ament_files():
    tree = ast.parse((ROOT / "setup.py").read_text())
    text = ast.unparse(tree)
    assert "share/ament_index/resource_index/packages" in text
    assert "resource/" in text and (ROOT / "resource" / "hump_predictor").is_file()
    assert "package.xml" in text
    assert "config/*.yaml" in text
    assert "hump-predictor = hump_predictor.cli.main:main" in text
    assert "hump_predictor_node = hump_predictor.ros.node:main" in text
    cfg = (ROOT / "setup.cfg").read_text()
    assert "script_dir=$base/lib/hump_predictor" in cfg
    assert "install_scripts=$base/lib/hump_predictor" in cfg


def _imports(path: Path) -> set[str]:
    """Top-level names of every absolute import in a file, at any depth (incl. functions)."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _third_party(paths, root: Path = ROOT) -> dict[str, set[str]]:
    """Third-party import name -> files importing it (stdlib and our own modules skipped)."""
    found: dict[str, set[str]] = {}
    for path in paths:
        for name in _imports(path):
            if name in sys.stdlib_module_names or name in OWN or name == "__future__":
                continue
            found.setdefault(name, set()).add(str(path.relative_to(root)))
    return found


def _check_covered(found: dict[str, set[str]], declared: set[str], what: str) -> list[str]:
    problems = []
    for name, files in sorted(found.items()):
        key = IMPORT_TO_ROSDEP.get(name)
        if name in PIP_ONLY:
            continue
        if key is None:
            problems.append(
                f"import {name!r} ({', '.join(sorted(files))}) has no rosdep key in "
                "IMPORT_TO_ROSDEP (test/unit/test_package_manifest.py)"
            )
        elif key not in declared:
            problems.append(
                f"import {name!r} ({', '.join(sorted(files))}) needs <{what}>{key}</{what}> "
                "in package.xml"
            )
    return problems


def test_dependencies_cover_imports(main_pkg):
    core_files = sorted(CORE_DIR.rglob("*.py"))
    test_files = sorted(TEST_DIR.rglob("*.py"))
    assert core_files and test_files
    run = _names(main_pkg.exec_depends)
    problems = _check_covered(_third_party(core_files), run, "exec_depend")
    problems += _check_covered(
        _third_party(test_files), run | _names(main_pkg.test_depends), "test_depend"
    )
    assert not problems, "\n".join(problems)


def test_dependency_scan_sees_imports(tmp_path):
    """The scanner itself: finds nested/function-level imports, skips stdlib and relative."""
    src = tmp_path / "m.py"
    src.write_text(
        "import os, numpy.linalg\nfrom . import x\nfrom yaml import safe_load\n"
        "def f():\n    import frobnicate_lib\n    from scipy.stats import norm\n"
    )
    found = _third_party([src], root=tmp_path)
    assert set(found) == {"numpy", "yaml", "frobnicate_lib", "scipy"}
    problems = _check_covered(found, {"python3-numpy", "python3-yaml"}, "exec_depend")
    assert any("'frobnicate_lib'" in p and "no rosdep key" in p for p in problems)
    assert any("python3-scipy" in p for p in problems)
    assert len(problems) == 2


NUMERIC = re.compile(r"^(u?int(8|16|32|64)|float(32|64)|byte|char)(\[\d*\])?$")


@pytest.mark.parametrize("msg", sorted((MSG_PKG / "msg").glob("*.msg")), ids=lambda p: p.name)
def test_msg_fields_document_units(msg):
    fields = 0
    for lineno, raw in enumerate(msg.read_text().splitlines(), 1):
        code, _, comment = raw.partition("#")
        parts = code.split()
        if not parts:
            continue
        fields += 1
        where = f"{msg.name}:{lineno}: {raw.strip()}"
        assert len(parts) == 2, f"{where}: expected '<type> <name>[=value]'"
        typ, name = parts
        assert comment.strip(), f"{where}: every field and constant needs a comment"
        if "=" in name:
            continue  # constant
        if NUMERIC.match(typ):
            assert re.search(r"\[[^\]]+\]", comment), f"{where}: numeric field needs a [unit]"
    assert fields > 0


def test_pip_only_dependencies_are_declared_for_pip():
    """What rosdep cannot install is named in package.xml's comment and setup.py's extras."""
    manifest = (ROOT / "package.xml").read_text()
    setup_py = (ROOT / "setup.py").read_text()
    for name in sorted(PIP_ONLY):
        assert name in manifest, f"package.xml does not name {name}"
        assert f'"{name}"' in setup_py, f"setup.py extras_require lacks {name}"
        assert name not in IMPORT_TO_ROSDEP
