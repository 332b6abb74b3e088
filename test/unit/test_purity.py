"""The physics core stays free of ROS: only the adapter modules may import rclpy or *_msgs.

Checked twice: statically with ast (every import statement at any depth, plus
importlib.import_module/__import__ calls with a literal name), and dynamically by importing
every core module in a fresh interpreter and looking at sys.modules.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "hump_predictor"

# The ROS adapter modules: the only modules of hump_predictor/ that may import rclpy or
# message packages. Everything else is the pure-Python core (usable without ROS, e.g. by
# the command-line tool and the paper reproductions). Paths relative to hump_predictor/.
ROS_ADAPTER_MODULES = frozenset(
    {
        "node.py",
        "conversions.py",
        "ros_io.py",
        "ros_demo.py",
        "stream.py",
        "record.py",
        "replay_live.py",
    }
)


# The command-line front end dispatches some commands (synth-stream, record, live replay) to
# adapter modules. It may import them inside a command's function only, so importing the
# CLI, and running its pure commands, still loads no ROS (checked at run time below).
LAZY_DISPATCHERS = frozenset({"cli.py"})

IMPORT_FUNCS = {"__import__", "import_module"}


def is_forbidden(module: str) -> bool:
    top = module.split(".")[0]
    return top == "rclpy" or top.endswith("_msgs") or top.startswith("rosidl_")


def core_files() -> list[Path]:
    return sorted(
        p for p in PKG.rglob("*.py") if p.relative_to(PKG).as_posix() not in ROS_ADAPTER_MODULES
    )


def _adapter_names() -> set[str]:
    return {name.removesuffix(".py").replace("/", ".") for name in ROS_ADAPTER_MODULES}


def forbidden_imports(path: Path, root: Path = ROOT) -> list[str]:
    """'line: module' for each import of ROS (or of an adapter module) in the file."""
    adapters = _adapter_names()
    problems = []
    tree = ast.parse(path.read_text(), filename=str(path))
    lazy = set()
    if path.name in LAZY_DISPATCHERS:
        lazy = {
            id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) for n in ast.walk(f)
        }
    for node in ast.walk(tree):
        modules: list[str] = []
        if isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level == 0:
                modules = [base]
                if base == "hump_predictor":
                    modules += [f"hump_predictor.{a.name}" for a in node.names]
            else:  # relative: from . import node / from .node import x
                rel = [base] if base else [a.name for a in node.names]
                modules = [f"hump_predictor.{m}" for m in rel]
        elif (
            isinstance(node, ast.Call)
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and (
                (isinstance(node.func, ast.Name) and node.func.id in IMPORT_FUNCS)
                or (isinstance(node.func, ast.Attribute) and node.func.attr in IMPORT_FUNCS)
            )
        ):
            modules = [node.args[0].value]
        for module in modules:
            sub = module.removeprefix("hump_predictor.")
            adapter = module.startswith("hump_predictor.") and sub in adapters
            if is_forbidden(module) or (adapter and id(node) not in lazy):
                problems.append(f"{path.relative_to(root)}:{node.lineno}: {module}")
    return problems


def test_there_is_a_core():
    files = core_files()
    assert PKG / "__init__.py" in files
    assert len(files) >= 1


def test_core_modules_do_not_import_ros():
    files = core_files()
    assert files, "no core module scanned"
    problems = [p for f in files for p in forbidden_imports(f)]
    assert not problems, (
        "core modules must not import rclpy, *_msgs or ROS adapter modules "
        f"(allowed only in {sorted(ROS_ADAPTER_MODULES)}):\n" + "\n".join(problems)
    )


def test_checker_catches_ros_imports(tmp_path):
    src = tmp_path / "bad.py"
    src.write_text(
        "import math\nimport rclpy.node\nfrom std_msgs.msg import Header\n"
        "def f():\n    from hump_predictor_msgs.msg import SpeedEnvelope\n"
        "    from . import node\n    from .conversions import x\n"
        "    import importlib\n    importlib.import_module('rclpy')\n"
        "from hump_predictor import ros_io, dynamics\nimport numpy\n"
    )
    found = [p.split(": ", 1)[1] for p in forbidden_imports(src, root=tmp_path)]
    assert sorted(found) == sorted(
        {
            "rclpy.node",
            "std_msgs.msg",
            "hump_predictor_msgs.msg",
            "hump_predictor.ros.node",
            "hump_predictor.ros.conversions",
            "rclpy",
            "hump_predictor.ros.harness",
        }
    )


def test_only_the_cli_may_dispatch_lazily(tmp_path):
    src = tmp_path / "cli.py"
    src.write_text(
        "import rclpy\nfrom . import stream\n"
        "def run():\n    from .stream import main\n    import rclpy.node\n"
    )
    found = sorted(p.split(": ", 1)[1] for p in forbidden_imports(src, root=tmp_path))
    assert found == ["hump_predictor.ros.stream", "rclpy", "rclpy.node"]
    other = tmp_path / "dynamics.py"
    other.write_text("def run():\n    from .stream import main\n")
    assert [p.split(": ", 1)[1] for p in forbidden_imports(other, root=tmp_path)] == [
        "hump_predictor.ros.stream"
    ]


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def test_importing_core_loads_no_ros():
    # __main__ modules run a program when imported; their imports are still checked by ast.
    modules = [_module_name(p) for p in core_files() if p.name != "__main__.py"]
    assert modules
    script = """
import importlib, json, sys
bad = {}
for name in json.loads(sys.argv[1]):
    importlib.import_module(name)
    ros = sorted(m for m in sys.modules
                 if m.split('.')[0] == 'rclpy' or m.split('.')[0].endswith('_msgs'))
    if ros:
        bad[name] = ros[:5]
        break
print(json.dumps(bad))
"""
    proc = subprocess.run(
        [sys.executable, "-c", script, json.dumps(modules)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"importing the core failed:\n{proc.stdout}\n{proc.stderr}"
    bad = json.loads(proc.stdout.strip().splitlines()[-1])
    assert not bad, f"importing core module(s) loaded ROS modules: {bad}"
