"""``calibration.file`` at start-up: the season file named in the parameters is put in force."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig, with_calibration_file
from hump_predictor.params.declarations import defaults


def season_file(path: Path, season: str = "summer", empty_mean: object = 2.4) -> Path:
    path.write_text(
        yaml.safe_dump(
            {
                "season": season,
                "calibration_id": f"fitted-{season}-7",
                "empty": {"resistance_mean_permille": empty_mean, "resistance_std_permille": 0.5},
                "loaded": {"resistance_mean_permille": 1.4, "resistance_std_permille": 0.3},
            }
        )
    )
    return path


def test_a_good_file_is_in_force_for_its_season(tmp_path: Path) -> None:
    values = {**defaults(), "calibration.file": str(season_file(tmp_path / "s.yaml"))}
    config = PredictorConfig.from_parameters(with_calibration_file(values))
    active = config.calibration.active
    assert config.calibration.active_season == "summer"
    assert active.calibration_id == "fitted-summer-7"
    assert active.empty.mean == pytest.approx(2.4) and active.loaded.std == pytest.approx(0.3)
    assert config.values["calibration.summer.calibration_id"] == "fitted-summer-7"
    # another season's file changes that season and leaves the active one alone
    winter = {**defaults(), "calibration.file": str(season_file(tmp_path / "w.yaml", "winter"))}
    config = PredictorConfig.from_parameters(with_calibration_file(winter))
    assert config.calibration.seasons["winter"].calibration_id == "fitted-winter-7"
    assert (
        config.calibration.active.calibration_id == defaults()["calibration.summer.calibration_id"]
    )


def test_without_a_file_nothing_changes() -> None:
    assert with_calibration_file(defaults()) == defaults()


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: str(d / "missing.yaml"), "calibration.file"),
        (lambda d: str(season_file(d / "bad.yaml", empty_mean=0.0019)), "empty_resistance_mean"),
        (lambda d: str(season_file(d / "odd.yaml", season="monsoon")), "calibrated seasons"),
        (lambda d: 17, "calibration.file"),
    ],
)
def test_a_bad_file_is_refused_by_name(tmp_path: Path, make, message: str) -> None:
    values = {**defaults(), "calibration.file": make(tmp_path)}
    with pytest.raises(InputError, match=message) as refused:
        with_calibration_file(values)
    assert str(refused.value).startswith("calibration.file")
