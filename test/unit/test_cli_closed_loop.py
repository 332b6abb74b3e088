"""``hump-predictor closed-loop``: the advice in closed loop, as a user runs it."""

from __future__ import annotations

import json

from helpers.command_line import cli


def test_closed_loop_json_has_both_runs_side_by_side_and_the_targets() -> None:
    out = cli("closed-loop", "--cuts", "3", "--seed", "1", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["cuts"] == 3 and data["seed"] == 1
    for run in ("advice", "fixed"):
        assert data[run]["cuts"] == 3
        assert set(data[run]["by_fill"]) == {"nearly_empty", "half", "nearly_full"}
        share = data[run]["stop_short_share"]
        assert 0.0 <= share <= 1.0
    assert data["feasible_window"]["all"]["cuts"] == 3
    assert set(data["targets"]) >= {"overspeed_met", "stop_short_feasible_met"}
    # the same seed, the same figures
    again = cli("closed-loop", "--cuts", "3", "--seed", "1", "--json")
    assert json.loads(again.stdout) == data


def test_closed_loop_text_shows_the_table_and_a_bad_count_exits_2() -> None:
    out = cli("closed-loop", "--cuts", "2")
    assert out.returncode == 0, out.stderr
    assert "outcome (from the truth)" in out.stdout and "advice" in out.stdout
    assert "by track fill" in out.stdout
    bad = cli("closed-loop", "--cuts", "0")
    assert bad.returncode == 2
    assert "cuts" in bad.stderr
