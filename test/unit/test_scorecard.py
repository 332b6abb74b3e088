"""calibrate's scores of the blind validation: hand-built rows of known answer."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hump_predictor.calibration.coasting import Scored, compare
from hump_predictor.calibration.scorecard import scorecard, scorecard_figure, scorecard_lines


def _rows(pits: np.ndarray, crps_mps: float, offset_mps: float = 0.0) -> list[dict]:
    rows = []
    for i, u in enumerate(pits):
        detector, chainage = ("retarder_entry", 60.0) if i % 2 else ("coupling_point", 300.0 + i)
        rows.append(
            {
                "detector_id": detector,
                "chainage_m": chainage,
                "inside": bool(0.05 <= u <= 0.95),
                "pit": float(u),
                "crps_mps": crps_mps,
                "predicted_p05_mps": 2.0,
                "predicted_p95_mps": 3.0 if i % 2 else 2.5,
                "error_mps": offset_mps + (u - 0.5),
            }
        )
    return rows


def test_scorecard_of_a_uniform_and_of_a_u_shaped_pit(tmp_path: Path) -> None:
    uniform = (np.arange(1000) + 0.5) / 1000  # 100 per bin, every other row per detector
    card = scorecard(Scored(_rows(uniform, 0.2)))
    assert card.n == 1000 and card.coverage == pytest.approx(0.9)
    assert card.by_detector.detector == ("retarder_entry", "coupling_point")
    np.testing.assert_allclose(card.by_detector.width_mps, [1.0, 0.5])
    assert card.uniformity.chi2 == pytest.approx(0.0) and card.uniformity.p_value > 0.99
    lines = scorecard_lines(card)
    assert "uniformity not rejected" in "\n".join(lines)
    assert any(line.strip().startswith("retarder_entry") for line in lines)
    # overconfident: too many readings in the outer bins
    u_shaped = np.concatenate([np.full(300, 0.02), np.full(300, 0.98), uniform[::2]])
    bad = scorecard(Scored(_rows(u_shaped, 0.3)))
    text = "\n".join(scorecard_lines(bad))
    assert "REJECTED" in text and "<- outside 85%-95%" in text
    path = scorecard_figure(bad, tmp_path)
    assert path.name == "validation_calibration.png" and path.stat().st_size > 10_000


def test_champion_challenger_compares_on_crps() -> None:
    uniform = (np.arange(200) + 0.5) / 200
    sharp, blunt = Scored(_rows(uniform, 0.10)), Scored(_rows(uniform, 0.15))
    verdict = compare(blunt, sharp)
    assert verdict.swap and "CRPS 0.1000 < 0.1500" in verdict.reason
    assert verdict.champion_crps_mps == pytest.approx(0.15)
    assert verdict.challenger_mae_mps == pytest.approx(0.25, abs=1e-3)
    assert not compare(sharp, blunt).swap
    # a lower CRPS bought with a miscalibrated band does not win
    miscalibrated = Scored(_rows(np.concatenate([np.full(60, 0.01), uniform[60:]]), 0.05))
    verdict = compare(blunt, miscalibrated)
    assert not verdict.swap and "coverage" in verdict.reason
