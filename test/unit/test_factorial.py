"""The factorial code is general: k factors, any number of levels."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.uncertainty.factorial import run_factorial


def model(x: dict) -> np.ndarray:
    return 2 * x["a"] + 3 * x["b"] + x["a"] * x["b"] + 0 * x["c"]


def test_three_factors_three_levels_known_model() -> None:
    levels = {"a": (0.0, 1.0, 2.0), "b": (-1.0, 0.0, 1.0), "c": (10.0, 20.0)}
    result = run_factorial(levels, model)
    assert result.design.shape == (18, 3)
    assert result.main["a"] == pytest.approx(4.0)  # 2 * (2 - 0), b averages to 0
    assert result.main["b"] == pytest.approx(6.0 + 2.0)  # 3 * 2 + a_mean(1) * 2
    assert result.main["c"] == pytest.approx(0.0)
    # half the change of a's effect between b = 1 and b = -1: 0.5 * ((2+1)*2 - (2-1)*2)
    assert result.interaction["a:b"] == pytest.approx(2.0)
    assert result.interaction["a:c"] == pytest.approx(0.0)


def test_two_level_interaction_equals_the_signed_contrast() -> None:
    rng = np.random.default_rng(3)
    table = dict(zip([(i, j) for i in (0, 1) for j in (0, 1)], rng.normal(size=4), strict=True))
    result = run_factorial(
        {"x": (0.0, 1.0), "y": (0.0, 1.0)},
        lambda d: np.array([table[(int(a), int(b))] for a, b in zip(d["x"], d["y"], strict=True)]),
    )
    sign = (2 * result.design[:, 0] - 1) * (2 * result.design[:, 1] - 1)
    contrast = result.response[sign > 0].mean() - result.response[sign < 0].mean()
    assert result.interaction["x:y"] == pytest.approx(contrast)
