"""The README quotes the colcon commands that CI runs (scripts/colcon_check.sh, tested by
test/dds/test_colcon.py), verbatim, so what the README says is what is tested."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "colcon_check.sh"
README = ROOT / "README.md"
BLOCK = re.compile(r"^# BEGIN README: (.+)\n(.*?)^# END README: \1$", re.M | re.S)


def script_blocks() -> dict[str, str]:
    """The script's README blocks: name -> the commands between its BEGIN and END lines."""
    return {m.group(1): m.group(2) for m in BLOCK.finditer(SCRIPT.read_text())}


def test_the_script_marks_its_readme_commands() -> None:
    blocks = script_blocks()
    assert set(blocks) == {"colcon build", "run from the install space"}
    assert "colcon build" in blocks["colcon build"]
    assert "install/setup.bash" in blocks["run from the install space"]


def test_the_readme_quotes_every_block_verbatim() -> None:
    fences = re.findall(r"^```sh\n(.*?)^```$", README.read_text(), re.M | re.S)
    for name, commands in script_blocks().items():
        assert any(commands in fence for fence in fences), (
            f"README.md has no ```sh block holding the commands of scripts/colcon_check.sh's "
            f"'{name}' block, verbatim:\n{commands}"
        )
