"""Seasonal resistance calibrations: the priors the node draws f_eq from.

A calibration gives, for one season, a gamma distribution of the equivalent
resistance f_eq [permille] per loading state, and an identifier stamped on
every envelope it produces.  A cut of unknown loading draws from a mixture of
the loaded and empty priors, widened to be at least 10 % wider than either,
so an unknown cut is never predicted with the confidence of a known one.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from hump_predictor.checks import InputError, in_range, permille, read_yaml
from hump_predictor.params.declarations import RESISTANCE_STD_LIMIT_PERMILLE, ParameterValue
from hump_predictor.physics.inputs import RESISTANCE_LIMIT_PERMILLE, Loading
from hump_predictor.uncertainty.distributions import Distribution, Gamma, Mixture, check_support

SEASON_NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")
UNKNOWN_WIDER = 1.1  # unknown loading: at least 10 % wider than the wider known prior


@dataclass(frozen=True)
class SeasonCalibration:
    """The resistance priors of one season.

    Attributes
    ----------
    season : str
    calibration_id : str
    empty, loaded : Gamma
        f_eq distributions [permille].
    """

    season: str
    calibration_id: str
    empty: Gamma
    loaded: Gamma

    def resistance(self, loading: Loading, unknown_loaded_share: float) -> Distribution:
        """The f_eq distribution [permille] for a cut of the given loading."""
        if loading is Loading.EMPTY:
            return self.empty
        if loading is Loading.LOADED:
            return self.loaded
        return unknown_loading_prior(self.loaded, self.empty, float(unknown_loaded_share))

    def as_parameters(self) -> dict[str, ParameterValue]:
        """The ``calibration.<season>.*`` parameter values of this calibration."""
        prefix = f"calibration.{self.season}"
        return {
            f"{prefix}.calibration_id": self.calibration_id,
            f"{prefix}.empty_resistance_mean_permille": self.empty.mean,
            f"{prefix}.empty_resistance_std_permille": self.empty.std,
            f"{prefix}.loaded_resistance_mean_permille": self.loaded.mean,
            f"{prefix}.loaded_resistance_std_permille": self.loaded.std,
        }


def unknown_loading_prior(loaded: Gamma, empty: Gamma, loaded_share: float) -> Mixture:
    """The f_eq prior of a cut whose loading is unknown [permille].

    A mixture of the loaded and empty priors with weights ``loaded_share`` and
    ``1 - loaded_share``, both components widened by one common factor, just
    enough that the mixture's standard deviation is at least
    ``UNKNOWN_WIDER`` times that of the wider prior (never narrowed).
    """
    weights = (loaded_share, 1.0 - loaded_share)
    parts = (loaded, empty)
    mean = sum(w * g.mean for w, g in zip(weights, parts, strict=True))
    between = sum(w * (g.mean - mean) ** 2 for w, g in zip(weights, parts, strict=True))
    within = sum(w * g.std**2 for w, g in zip(weights, parts, strict=True))
    target = (UNKNOWN_WIDER * max(loaded.std, empty.std)) ** 2
    factor = max(1.0, np.sqrt(max(target - between, 0.0) / within))
    return Mixture(tuple(Gamma(g.mean, g.std * factor) for g in parts), weights)


def season_from_parameters(season: str, values: Mapping[str, object]) -> SeasonCalibration:
    """Build one season's calibration from ``calibration.<season>.*`` values."""
    prefix = f"calibration.{season}"

    def gamma(loading: str) -> Gamma:
        mean_key = f"{prefix}.{loading}_resistance_mean_permille"
        std_key = f"{prefix}.{loading}_resistance_std_permille"
        mean = _positive_permille(mean_key, values[mean_key], RESISTANCE_LIMIT_PERMILLE)
        std = _positive_permille(std_key, values[std_key], RESISTANCE_STD_LIMIT_PERMILLE)
        prior = Gamma(mean, std)
        check_support(
            mean_key.replace("_mean_permille", ""),
            prior,
            "permille",
            0.0,
            RESISTANCE_LIMIT_PERMILLE,
        )
        return prior

    ident = values[f"{prefix}.calibration_id"]
    if not isinstance(ident, str) or not ident.strip() or len(ident) > 128:
        raise InputError(f"{prefix}.calibration_id", ident, "-", "a non-empty id of <= 128 chars")
    return SeasonCalibration(season, ident, gamma("empty"), gamma("loaded"))


def _positive_permille(field: str, value: object, high: float) -> float:
    """A per-mille value in (0, ``high``]: the per-mille check names 0.0013 as a ratio."""
    checked = permille(field, value, 0.0, high)
    return in_range(field, checked, "permille", 0.0, high, low_open=True)


def check_season_name(field: str, season: object) -> str:
    """A season name: lower-case letters, digits and underscores, starting with a letter."""
    if not isinstance(season, str) or not SEASON_NAME.match(season):
        raise InputError(field, season, "-", "a season name such as 'winter' ([a-z][a-z0-9_]*)")
    return season


def load_season_file(path: str | Path) -> SeasonCalibration:
    """Read a season calibration YAML, as ``hump-predictor calibrate`` writes it.

    The file holds ``season``, ``calibration_id`` and, for ``empty`` and
    ``loaded``, ``resistance_mean_permille`` and ``resistance_std_permille``.
    """
    data = read_yaml("calibration.file", path)
    if not isinstance(data, dict):
        raise InputError("calibration.file", str(path), "file", "a YAML mapping")
    season = check_season_name("season", data.get("season"))
    values: dict[str, object] = {
        f"calibration.{season}.calibration_id": data.get("calibration_id")
    }
    for loading in ("empty", "loaded"):
        block = data.get(loading)
        if not isinstance(block, dict):
            raise InputError(
                loading,
                block,
                "-",
                "a mapping with resistance_mean_permille and resistance_std_permille",
            )
        for stat in ("mean", "std"):
            key = f"resistance_{stat}_permille"
            if key not in block:
                raise InputError(f"{loading}.{key}", None, "permille", "a value")
            values[f"calibration.{season}.{loading}_{key}"] = block[key]
    return season_from_parameters(season, values)


def write_season_file(
    calibration: SeasonCalibration, path: str | Path, extra: Mapping[str, object]
) -> None:
    """Write a season calibration YAML that :func:`load_season_file` reads back.

    ``extra`` is added under ``provenance`` (split, data, fit diagnostics).
    """
    data = {
        "season": calibration.season,
        "calibration_id": calibration.calibration_id,
        "empty": {
            "resistance_mean_permille": calibration.empty.mean,
            "resistance_std_permille": calibration.empty.std,
        },
        "loaded": {
            "resistance_mean_permille": calibration.loaded.mean,
            "resistance_std_permille": calibration.loaded.std,
        },
        "provenance": dict(extra),
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False))
