"""Every parameter of hump_predictor_node, declared once.

Each entry gives the name, the type, the default, a description that states
the meaning and the unit, the accepted range, and whether the value is
structural (read-only after start-up).  The node turns the table into
ParameterDescriptors; :mod:`hump_predictor.params.config` validates values against it
and across parameters; ``config/hump_predictor.yaml`` documents the same keys
(a test keeps the three in step).  Seasonal calibration parameters are
generated per season named in ``calibration.seasons``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from hump_predictor.physics.profile import default_yard

_YARD = default_yard()
DEFAULT_SEASONS = ("winter", "spring", "summer", "autumn")
# Illustrative design-rule-like priors per season [permille]: (empty mean, std, loaded mean, std)
DEFAULT_CALIBRATION = {
    "winter": (2.6, 0.8, 1.8, 0.5),
    "spring": (2.1, 0.7, 1.5, 0.45),
    "summer": (1.9, 0.67, 1.3, 0.4),
    "autumn": (2.2, 0.7, 1.5, 0.45),
}


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter.

    Attributes
    ----------
    name : str
        Dotted parameter name.
    default : bool, int, float, str or list
        Default value; its Python type fixes the ROS parameter type.
    description : str
        Meaning, with the unit in brackets.
    low, high : float or None
        Inclusive range of a number, or of every element of a number array.
    read_only : bool
        Structural: fixed once the node has started.
    """

    name: str
    default: object
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = False

    @property
    def unit(self) -> str:
        """The unit given in brackets at the end of the description ("-" if none)."""
        start = self.description.rfind("[")
        return self.description[start + 1 : self.description.rfind("]")] if start >= 0 else "-"

    @property
    def kind(self) -> str:
        """``bool``, ``int``, ``float``, ``str``, ``float[]`` or ``str[]``."""
        value = self.default
        if isinstance(value, list):
            return "str[]" if value and isinstance(value[0], str) else "float[]"
        return type(value).__name__


def _static() -> list[ParameterSpec]:
    p = ParameterSpec
    mapping = _YARD.to_mapping()
    return [
        # -- the hump profile (structural) --
        p(
            "profile.section_length_m",
            [float(x) for x in mapping["section_length_m"]],
            "Length of each profile section, from the release point [m]",
            0.0,
            5000.0,
            True,
        ),
        p(
            "profile.section_gradient_permille",
            [float(x) for x in mapping["section_gradient_permille"]],
            "Gradient of each section, positive downhill, negative for a counter-slope; 18 "
            "means 18 permille, never 0.018 [permille]",
            -80.0,
            80.0,
            True,
        ),
        p(
            "profile.section_extra_resistance_permille",
            [float(x) for x in mapping["section_extra_resistance_permille"]],
            "Switch and curve resistance added on each section [permille]",
            0.0,
            20.0,
            True,
        ),
        p(
            "profile.chainage_name",
            list(mapping["chainage_name"]),
            "Names of the fixed report chainages (retarders, switches, coupling point) [-]",
            read_only=True,
        ),
        p(
            "profile.chainage_m",
            [float(x) for x in mapping["chainage_m"]],
            "Report chainages, strictly increasing [m from the release point]",
            0.0,
            5000.0,
            True,
        ),
        p(
            "track_bearing_deg",
            180.0,
            "Direction of motion down the hump, clockwise from true north; projects the wind "
            "onto the track [deg]",
            0.0,
            360.0,
            True,
        ),
        p(
            "autostart",
            True,
            "Configure and activate the lifecycle node at start-up, without a lifecycle "
            "manager [-]",
            read_only=True,
        ),
        # -- physical constants --
        p("physics.gravity_mps2", 9.81, "Gravitational acceleration g [m/s^2]", 9.7, 9.9, True),
        p("physics.air_density_kgpm3", 1.225, "Air density rho [kg/m^3]", 0.9, 1.5),
        p(
            "vehicle.kappa",
            0.06,
            "Rotating-mass coefficient kappa, m_eff = m (1 + kappa) [-]",
            0.0,
            0.5,
        ),
        p(
            "vehicle.frontal_area_m2",
            9.5,
            "Frontal area A of a cut unless the release overrides it [m^2]",
            1.0,
            30.0,
        ),
        p(
            "vehicle.drag_coefficient",
            1.2,
            "Drag coefficient C_D of a cut unless the release overrides it [-]",
            0.1,
            5.0,
        ),
        # -- the ensemble --
        p("ensemble.samples", 10_000, "Monte Carlo samples per release [-]", 100, 200_000),
        p(
            "ensemble.seed",
            0,
            "Base seed; a release's ensemble is seeded with (seed, sequence) [-]",
            0,
            2**31 - 1,
        ),
        p(
            "ensemble.step_m",
            20.0,
            "Largest integration step of the accurate method [m]",
            0.5,
            50.0,
        ),
        p(
            "ensemble.release_speed_sigma_mps",
            0.03,
            "Standard deviation of the release radar [m/s]",
            0.0,
            1.0,
        ),
        p("ensemble.mass_sigma_pct", 1.0, "Standard deviation of the weighed mass [%]", 0.0, 20.0),
        p(
            "ensemble.gradient_sigma_permille",
            0.3,
            "Standard deviation of the surveyed gradient, common to all sections [permille]",
            0.0,
            5.0,
        ),
        # -- wind handling --
        p("wind.window_s", 60.0, "Averaging window of the anemometer samples [s]", 1.0, 3600.0),
        p(
            "wind.stale_after_s",
            30.0,
            "Age of the newest valid wind sample after which it is stale [s]",
            1.0,
            3600.0,
        ),
        p(
            "wind.future_tolerance_s",
            2.0,
            "A wind sample stamped further than this in the future is rejected [s]",
            0.0,
            60.0,
        ),
        p(
            "wind.sigma_floor_mps",
            0.5,
            "Smallest standard deviation of the sampled track wind [m/s]",
            0.0,
            10.0,
        ),
        p(
            "wind.gust_factor",
            0.5,
            "Share of the mean gust excess (gust - mean) added as wind spread [-]",
            0.0,
            2.0,
        ),
        p(
            "wind.fallback_mean_mps",
            0.0,
            "Mean track wind assumed when wind is stale or missing, positive = tailwind [m/s]",
            -30.0,
            30.0,
        ),
        p(
            "wind.fallback_sigma_mps",
            6.0,
            "Standard deviation of the fallback track wind, wide on purpose [m/s]",
            0.5,
            30.0,
        ),
        p(
            "wind.fallback_limit_mps",
            15.0,
            "The fallback wind is truncated to +/- this [m/s]",
            1.0,
            60.0,
        ),
        # -- releases --
        p(
            "release.stale_after_s",
            300.0,
            "No release for this long turns the release diagnostics STALE [s]",
            1.0,
            86_400.0,
        ),
        p(
            "release.future_tolerance_s",
            5.0,
            "A release stamped further than this in the future is rejected [s]",
            0.0,
            600.0,
        ),
        p(
            "release.max_age_s",
            60.0,
            "A release stamped longer than this before it is received is rejected (old_stamp): "
            "its cut is already well down the hump; 0 = no limit, for replaying recorded days "
            "to a live node; otherwise at least 1 [s]",
            0.0,
            86_400.0,
        ),
        p(
            "release.history",
            256,
            "Recent cuts kept for duplicate detection and measurement matching [-]",
            8,
            100_000,
        ),
        # -- decisions --
        p(
            "decision.coupling_chainage_name",
            "coupling_point",
            "Report chainage where cuts couple [-]",
        ),
        p(
            "decision.max_coupling_speed_mps",
            1.5,
            "Largest acceptable coupling speed, 1.5 m/s is about 5 km/h [m/s]",
            0.1,
            10.0,
        ),
        p(
            "decision.max_overspeed_probability",
            0.05,
            "OVERSPEED_RISK when P(coupling speed > limit) exceeds this [-]",
            0.0,
            1.0,
        ),
        p(
            "decision.max_stall_probability",
            0.01,
            "STALL_RISK when P(stopping before the coupling chainage) exceeds this [-]",
            0.0,
            1.0,
        ),
        p(
            "decision.min_arrival_probability",
            0.95,
            "LOW_ARRIVAL_PROBABILITY when P(reaching the coupling chainage) is below this [-]",
            0.0,
            1.0,
        ),
        p(
            "decision.retarder_chainage_names",
            ["retarder_1_entry", "retarder_2_entry"],
            "Report chainages of the retarders; each brings a faster cut to its exit speed, and "
            "the first one's energy demand is published [-]",
        ),
        p(
            "decision.retarder_exit_speeds_mps",
            [3.5, 1.6],
            "Target exit speed of each retarder, same order; downstream predictions assume it "
            "[m/s]",
            0.3,
            15.0,
        ),
        p(
            "decision.switch_chainage_names",
            ["switch_1", "switch_2", "switch_3", "switch_4"],
            "Switch chainages checked for catch-up between successive cuts [-]",
        ),
        p(
            "decision.min_headway_s",
            6.0,
            "CATCH_UP_RISK when the P5 time gap to the preceding cut at a switch is below "
            "this [s]",
            0.0,
            600.0,
        ),
        # -- online rollability update --
        p(
            "update.enabled",
            True,
            "Publish an updated envelope (UPDATED_FROM_MEASUREMENT) after each measured speed "
            "of a cut, for the chainages ahead of the detector [-]",
        ),
        p(
            "update.detector_sigma_mps",
            0.05,
            "Standard deviation of a detector's speed error, the likelihood of the update [m/s]",
            0.005,
            2.0,
        ),
        # -- calibration --
        p(
            "calibration.seasons",
            list(DEFAULT_SEASONS),
            "Seasons that have a calibration; each gets calibration.<season>.* parameters [-]",
            read_only=True,
        ),
        p(
            "calibration.locked",
            True,
            "Refuse every runtime change of the calibration.* parameters through set_parameters "
            "(anyone on the DDS domain can call it; see docs/security.md); false is the explicit "
            "unlock that allows runtime season switches and updates [-]",
            read_only=True,
        ),
        p(
            "calibration.active_season",
            "summer",
            "Season whose calibration is used for the next release [-]",
        ),
        p(
            "calibration.file",
            "",
            "Path of a season calibration YAML to load now (see config/season_example.yaml); "
            "empty = none [-]",
        ),
        p(
            "calibration.unknown_loaded_share",
            0.5,
            "LOADING_UNKNOWN cuts draw f_eq from a mixture of the loaded and empty priors "
            "with this loaded share, widened to 10 % above the wider prior [-]",
            0.0,
            1.0,
        ),
    ]


def season_parameters(season: str) -> list[ParameterSpec]:
    """The calibration parameters of one season: an id and a gamma prior per loading.

    The ranges start at 0 so that a value such as 0.0013 reaches the per-mille
    check, which names it as a probable ratio; zero itself is refused there too.
    """
    empty_mean, empty_std, loaded_mean, loaded_std = DEFAULT_CALIBRATION.get(
        season, DEFAULT_CALIBRATION["summer"]
    )
    prefix = f"calibration.{season}"
    p = ParameterSpec
    return [
        p(
            f"{prefix}.calibration_id",
            f"default-{season}",
            f"Identifier of the {season} calibration, stamped on every envelope [-]",
        ),
        p(
            f"{prefix}.empty_resistance_mean_permille",
            empty_mean,
            f"Mean equivalent resistance f_eq of empty cuts in {season} [permille]",
            0.0,
            30.0,
        ),
        p(
            f"{prefix}.empty_resistance_std_permille",
            empty_std,
            f"Standard deviation of f_eq of empty cuts in {season} [permille]",
            0.0,
            10.0,
        ),
        p(
            f"{prefix}.loaded_resistance_mean_permille",
            loaded_mean,
            f"Mean equivalent resistance f_eq of loaded cuts in {season} [permille]",
            0.0,
            30.0,
        ),
        p(
            f"{prefix}.loaded_resistance_std_permille",
            loaded_std,
            f"Standard deviation of f_eq of loaded cuts in {season} [permille]",
            0.0,
            10.0,
        ),
    ]


def parameter_table(seasons: Sequence[str] = DEFAULT_SEASONS) -> dict[str, ParameterSpec]:
    """All parameters, keyed by name, for the given seasons."""
    specs = _static()
    for season in seasons:
        specs.extend(season_parameters(season))
    return {s.name: s for s in specs}


def defaults(seasons: Sequence[str] = DEFAULT_SEASONS) -> dict[str, object]:
    """Default value of every parameter."""
    return {name: spec.default for name, spec in parameter_table(seasons).items()}
