"""Only hump_predictor.ros loads ROS, checked at run time.

The import contracts (.importlinter, run by test_lint.py) check the import statements; this
checks what importing actually loads: in a fresh interpreter, importing every module outside
hump_predictor/ros/, and running pure commands of the command-line tool (whose ROS commands
import hump_predictor.ros inside their functions only), leaves no rclpy or ROS message
package in sys.modules. (`replay --offline` is checked the same way in test/replay.)
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "hump_predictor"

# In a fresh interpreter: import each module in turn, then run each command line through
# cli.main.main; print, as JSON, the first step after which a ROS module was loaded.
CHECK = """
import contextlib, importlib, io, json, sys

def ros_loaded():
    return sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'
                  or m.split('.')[0] in ('rcl_interfaces', 'builtin_interfaces')
                  or m.split('.')[0].endswith('_msgs') or m.startswith('rosidl_'))

modules, commands = json.loads(sys.argv[1])
found = {}
for name in modules:
    importlib.import_module(name)
    if ros_loaded():
        found = {'step': 'import ' + name, 'ros': ros_loaded()[:5]}
        break
if not found:
    from hump_predictor.cli.main import main
    for argv in commands:
        with contextlib.redirect_stdout(io.StringIO()):
            try:
                code = main(argv)
            except SystemExit as stop:  # --help
                code = stop.code
        if code:
            raise SystemExit(f'{argv} exited {code}')
        if ros_loaded():
            found = {'step': ' '.join(['hump-predictor', *argv]), 'ros': ros_loaded()[:5]}
            break
print(json.dumps(found))
"""

PURE_COMMANDS = [["--help"], ["reproduce", "--help"], ["simulate"]]


def module_names(under: Path) -> list[str]:
    """Dotted names of the modules and packages in the source tree ``under``."""
    names = []
    for path in sorted(under.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        names.append(".".join(parts))
    return names


def first_ros_load(modules: list[str], commands: list[list[str]]) -> dict[str, object]:
    proc = subprocess.run(
        [sys.executable, "-c", CHECK, json.dumps([modules, commands])],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, f"the check failed:\n{proc.stdout}\n{proc.stderr}"
    found: dict[str, object] = json.loads(proc.stdout.strip().splitlines()[-1])
    return found


def test_everything_outside_ros_and_the_pure_commands_load_no_ros() -> None:
    modules = [m for m in module_names(PKG) if m.split(".")[:2] != ["hump_predictor", "ros"]]
    assert "hump_predictor.cli.main" in modules and "hump_predictor.physics" in modules
    assert first_ros_load(modules, PURE_COMMANDS) == {}


def test_the_check_sees_a_module_that_loads_ros() -> None:
    found = first_ros_load(["hump_predictor.physics", "hump_predictor.ros.messages"], [])
    assert found["step"] == "import hump_predictor.ros.messages"
    assert found["ros"]
