"""The blind scores kept by column: the rows they give back, their metrics and columns."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hump_predictor.calibration.scored import COLUMNS, Scored
from hump_predictor.paper.figures import calibration_figures


def _row(i: int) -> dict[str, object]:
    return {
        "run": f"2026-06-0{i % 3}/cut_{i // 2}",
        "season": "summer",
        "loading": ("empty", "loaded")[i % 2],
        "track": str(1 + i % 8),
        "route_group": ("group_a", "group_b")[i % 8 >= 4],
        "wind_mps": -3.0 + 0.5 * i,
        "wind_class": ("headwind", "calm", "tailwind")[i % 3],
        "mass_kg": 20_000.0 + 1_000 * i,
        "release_speed_mps": 1.2,
        "detector_id": ("master_radar", "coupling_point")[i % 2],
        "chainage_m": 60.0 + i,
        "measured_mps": 2.0 + 0.01 * i,
        "predicted_p05_mps": 1.5,
        "predicted_p50_mps": 2.0,
        "predicted_p95_mps": 2.5,
        "error_mps": 0.01 * i - 0.2,
        "inside": i % 5 != 0,
        "pit": (i + 0.5) / 40,
        "crps_mps": 0.1 + 0.001 * i,
    }


def test_rows_come_back_as_they_went_in_in_column_order() -> None:
    rows = [_row(i) for i in range(40)]
    scored = Scored(rows)
    assert len(scored) == 40 and scored.rows == rows
    assert list(scored.rows[0]) == list(COLUMNS)
    np.testing.assert_array_equal(scored.column("error_mps"), [r["error_mps"] for r in rows])
    np.testing.assert_array_equal(scored.column("inside"), [r["inside"] for r in rows])
    assert list(scored.column("detector_id")) == [r["detector_id"] for r in rows]
    with pytest.raises(KeyError):
        scored.column("speed")


def test_a_partial_row_holds_nan_and_empty_texts() -> None:
    (row,) = Scored([{"error_mps": 0.1, "inside": True}]).rows
    assert row["error_mps"] == 0.1 and row["inside"] is True
    assert math.isnan(row["pit"]) and row["run"] == "" and row["detector_id"] == ""


def test_extend_keeps_the_order_and_repeated_texts_are_shared() -> None:
    rows = [_row(i) for i in range(30)]
    a, b = Scored(rows[:10]), Scored(rows[10:])
    a.extend(b)
    assert a.rows == rows
    twice = Scored([{"run": "/".join(("day", "cut_1"))}, {"run": "/".join(("day", "cut_1"))}])
    first, second = twice.texts("run")
    assert first == second and first is second  # one key object for a run's readings


def test_metrics_group_like_the_rows_do() -> None:
    rows = [_row(i) for i in range(40)]
    by_group = Scored(rows).metrics("loading", "wind_class")
    assert len(by_group) == 6 and list(by_group) == sorted(by_group)
    for (loading, wind), m in by_group.items():
        members = [r for r in rows if r["loading"] == loading and r["wind_class"] == wind]
        assert m.count == len(members)
        assert m.bias_mps == pytest.approx(np.mean([r["error_mps"] for r in members]))
        assert m.coverage == pytest.approx(np.mean([r["inside"] for r in members]))
        assert m.crps_mps == pytest.approx(np.mean([r["crps_mps"] for r in members]))


def test_validation_plots_draw_a_seeded_sample_of_a_large_set(tmp_path: Path) -> None:
    scored = Scored([_row(i) for i in range(300)])
    columns = {key: scored.column(key) for key in COLUMNS}
    paths = calibration_figures(columns, tmp_path / "all")
    sampled = calibration_figures(columns, tmp_path / "some", max_points=50)
    again = calibration_figures(columns, tmp_path / "again", max_points=50)
    for a, b in zip(paths, sampled, strict=True):
        assert a.read_bytes()[:4] == b"\x89PNG"
        assert b.read_bytes() != a.read_bytes()  # fewer points drawn, and the title says so
    assert [p.read_bytes() for p in sampled] == [p.read_bytes() for p in again]
    with pytest.raises(TypeError, match="mass_kg"):
        calibration_figures({**columns, "mass_kg": columns["run"]}, tmp_path / "bad")
