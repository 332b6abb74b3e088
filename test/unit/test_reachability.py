"""Every parameter reaches what it documents: a declared parameter that nothing reads fails.

For each parameter in the declaration table there is a probe: a small, seeded scenario run
through the prediction service that returns the quantity the parameter documents (the
release envelope, a decision flag, the wind estimate, the online update, the diagnostics,
the admission of a release...).  The test perturbs the parameter within its range and
asserts that the quantity changes.  A numeric parameter without a probe fails the test, so a
parameter cannot be declared without a use.  ``physics.gravity_mps2`` once had none on the
release envelope (g = 9.7 and 9.9 gave the same P50): this is the test that found it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import pytest

from helpers.releases import release
from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig, check_value
from hump_predictor.params.declarations import (
    DEFAULT_SEASONS,
    Kind,
    ParameterValue,
    defaults,
    parameter_table,
)
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor

T0 = 1_800_000_000.0  # [s since the epoch]
RELEASE_S = T0 + 100.0
SAMPLES = 300  # small ensembles: the whole test runs in a few seconds
BASE: dict[str, ParameterValue] = {**defaults(), "ensemble.samples": SAMPLES}
YARDS = resources.files("hump_predictor.physics") / "yards"

# -- scenarios -----------------------------------------------------------------------------


def _predictor(config: PredictorConfig, wind_age_s: float = 1.0) -> Predictor:
    """A predictor that has seen 30 s of gusty, veering wind, the newest ``wind_age_s`` old."""
    p = Predictor(config, T0)
    newest = RELEASE_S - wind_age_s
    for i in range(30):
        stamp = newest - 29 + i
        p.on_wind(WindSample(stamp, "a", 4.0 + 0.1 * i, 30.0 + 2.0 * i, 7.0), stamp)
    return p


def _envelope_of(config: PredictorConfig, release: Release) -> object:
    outcome = _predictor(config).on_release(release, release.stamp_s)
    assert outcome.envelope is not None, outcome.problems
    return outcome.envelope


def release_envelope(config: PredictorConfig) -> object:
    """The envelope of a loaded cut (all of it: percentiles, probabilities, flags, ids)."""
    return _envelope_of(config, release(1, RELEASE_S))


def empty_cut_envelope(config: PredictorConfig) -> object:
    """The envelope of an empty cut."""
    return _envelope_of(config, release(1, RELEASE_S, loading=Loading.EMPTY, mass_kg=22_000.0))


def unknown_cut_envelope(config: PredictorConfig) -> object:
    """The envelope of a cut of unknown loading."""
    return _envelope_of(config, release(1, RELEASE_S, loading=Loading.UNKNOWN))


def decision_flags(config: PredictorConfig) -> object:
    """The status bits of the loaded cut (it stalls with a small probability, and overspeeds)."""
    return _envelope_of(config, release(1, RELEASE_S)).status  # type: ignore[attr-defined]


def overspeed_probability(config: PredictorConfig) -> object:
    """P(coupling speed > limit) of the loaded cut."""
    return _envelope_of(config, release(1, RELEASE_S)).coupling_overspeed_probability  # type: ignore[attr-defined]


def exit_speed_advice(config: PredictorConfig) -> object:
    """The loaded cut's exit-speed advice (windows, advice, energies) and its status bits."""
    envelope = _envelope_of(config, release(1, RELEASE_S))
    return envelope.advice, envelope.status  # type: ignore[attr-defined]


def near_coupling_advice(config: PredictorConfig) -> object:
    """The advice of a loaded cut to a nearly full track 3 (its window is open)."""
    p = _predictor(config)
    assert p.on_occupancy(Occupancy(RELEASE_S - 1.0, "3", 60.0, 40), RELEASE_S) is None
    envelope = _envelope_of_predictor(p, release(1, RELEASE_S))
    return envelope.advice, envelope.status  # type: ignore[attr-defined]


def first_track_envelope(config: PredictorConfig) -> object:
    """The envelope of a loaded cut to the yard's first track."""
    return _envelope_of(config, release(1, RELEASE_S, destination_track=config.yard.tracks[0]))


def catch_up(config: PredictorConfig) -> object:
    """Catch-up gap and flags of a cut to track 5 released 30 s after one to track 3."""
    p = _predictor(config)
    assert p.on_release(release(1, RELEASE_S), RELEASE_S).envelope is not None
    second = release(2, RELEASE_S + 30.0, destination_track="5")
    envelope = p.on_release(second, second.stamp_s).envelope
    assert envelope is not None
    return envelope.catch_up_gap_p05_s, envelope.status


def follower_coupling(config: PredictorConfig) -> object:
    """The coupling point of a cut released while a 3-wagon cut is on its way to its track."""
    p = _predictor(config)
    assert p.on_release(release(1, RELEASE_S, wagon_count=3), RELEASE_S).envelope is not None
    envelope = p.on_release(release(2, RELEASE_S + 20.0), RELEASE_S + 20.0).envelope
    assert envelope is not None
    return envelope.coupling_chainage_m


def follower_of_a_short_cut(config: PredictorConfig) -> object:
    """P(arriving at its coupling point) of a cut released 600 s after a slow one, which
    stops short on the track (600 m free) in some of its samples: it couples on that cut's
    rear while the gap is open, and the yard closes it trim_after_s after that cut stood."""
    p = _predictor(config)
    assert p.on_occupancy(Occupancy(RELEASE_S - 1.0, "3", 600.0, 4), RELEASE_S) is None
    slow = release(1, RELEASE_S, speed_mps=0.6)
    assert p.on_release(slow, RELEASE_S).envelope is not None
    later = _envelope_of_predictor(p, release(2, RELEASE_S + 600.0))
    return later.arrival_probability[-1]  # type: ignore[attr-defined]


def fill_flags(config: PredictorConfig) -> object:
    """The status of a cut released 100 s after its track's occupancy report."""
    p = _predictor(config)
    assert p.on_occupancy(Occupancy(RELEASE_S - 100.0, "3", 400.0, 10), RELEASE_S) is None
    return _envelope_of_predictor(p, release(1, RELEASE_S)).status  # type: ignore[attr-defined]


def _envelope_of_predictor(p: Predictor, cut: Release) -> object:
    outcome = p.on_release(cut, cut.stamp_s)
    assert outcome.envelope is not None, outcome.problems
    return outcome.envelope


def wind_estimate(config: PredictorConfig) -> object:
    """The wind estimate at the release, from fresh samples (one of them 5 s ahead)."""
    p = _predictor(config)
    p.on_wind(WindSample(RELEASE_S + 5.0, "a", 9.0, 200.0, 12.0), RELEASE_S)
    return p.wind.estimate(RELEASE_S)


def rolling_wind(config: PredictorConfig) -> object:
    """The wind's fluctuation during the roll (fitted to the anemometer's recent samples) and
    the release envelope it widens."""
    p = _predictor(config)
    envelope = _envelope_of_predictor(p, release(1, RELEASE_S))
    return p.wind.estimate(RELEASE_S).process, envelope


def aging_wind_estimate(config: PredictorConfig) -> object:
    """The wind estimate at the release when the newest sample is 40 s old."""
    return _predictor(config, wind_age_s=40.0).wind.estimate(RELEASE_S)


def fallback_wind(config: PredictorConfig) -> object:
    """The wind assumed when there is none."""
    return Predictor(config, T0).wind.estimate(RELEASE_S)


def admission(stamp_offset_s: float) -> Callable[[PredictorConfig], object]:
    def admitted(config: PredictorConfig) -> object:
        """Whether a release stamped ``stamp_offset_s`` from its receipt is refused, and why."""
        cut = release(1, RELEASE_S + stamp_offset_s)
        return Predictor(config, T0).on_release(cut, RELEASE_S).rejected

    return admitted


def measurement_matching(config: PredictorConfig) -> object:
    """Whether the first of 10 cuts can still be scored after the other 9 were released."""
    p = _predictor(config)
    for seq in range(1, 11):
        assert p.on_release(release(seq, RELEASE_S + seq), RELEASE_S + seq).envelope
    reading = Measurement(RELEASE_S + 30.0, "C1", "d1", 100.0, 4.0)
    return p.on_measurement(reading, reading.stamp_s).rejected


def online_update(config: PredictorConfig) -> object:
    """The envelope and posterior after a detector reads the cut at 100 m, 33 s after release."""
    p = _predictor(config)
    assert p.on_release(release(1, RELEASE_S), RELEASE_S).envelope is not None
    reading = Measurement(RELEASE_S + 33.0, "C1", "d1", 100.0, 4.3)
    outcome = p.on_measurement(reading, reading.stamp_s)
    assert outcome.rejected is None
    return outcome.updated, outcome.posterior


def envelope_after_couplings(config: PredictorConfig) -> object:
    """The envelope of a third cut after two cuts were read coupling 30 m beyond and 10 m
    short of their predicted coupling points (the learned coupling error)."""
    p = _predictor(config)
    for i, offset_m in ((1, 30.0), (2, -10.0)):
        envelope = p.on_release(release(i, RELEASE_S + i), RELEASE_S + i).envelope
        assert envelope is not None
        coupling_m = float(envelope.chainage_m[-1]) + offset_m
        reading = Measurement(RELEASE_S + 90.0 + i, f"C{i}", "coupling_point", coupling_m, 1.2)
        assert p.on_measurement(reading, reading.stamp_s).rejected is None
    third = p.on_release(release(3, RELEASE_S + 95.0), RELEASE_S + 95.0).envelope
    assert third is not None
    return third


def release_diagnostics(config: PredictorConfig) -> object:
    """The release status 400 s after start-up, with no release yet."""
    report = next(r for r in Predictor(config, T0).diagnostics(T0 + 400.0) if r.name == "releases")
    return report.level, report.message


def runtime_calibration_change(config: PredictorConfig) -> object:
    """Whether a runtime season switch is accepted."""
    try:
        return config.updated({"calibration.active_season": "winter"}).calibration.active_season
    except InputError as err:
        return str(err)


def calibrated_seasons(config: PredictorConfig) -> object:
    """The seasons that have a calibration."""
    return tuple(config.calibration.seasons)


# -- which probe covers which parameter ----------------------------------------------------


@dataclass(frozen=True)
class Reach:
    """A parameter's probe, the value it is perturbed to, and the scenario's other settings."""

    probe: Callable[[PredictorConfig], object]
    value: ParameterValue
    setting: Mapping[str, ParameterValue] = field(default_factory=dict)


def _season(season: str) -> dict[str, Reach]:
    """The calibration parameters of ``season``, probed with it active."""
    active = {"calibration.active_season": season}
    prefix = f"calibration.{season}"
    return {
        f"{prefix}.calibration_id": Reach(release_envelope, "probe-id", active),
        f"{prefix}.empty_resistance_mean_permille": Reach(empty_cut_envelope, 3.0, active),
        f"{prefix}.empty_resistance_std_permille": Reach(empty_cut_envelope, 1.0, active),
        f"{prefix}.loaded_resistance_mean_permille": Reach(release_envelope, 2.5, active),
        f"{prefix}.loaded_resistance_std_permille": Reach(release_envelope, 0.8, active),
    }


def authentication(offset_s: float) -> Callable[[PredictorConfig], object]:
    """The node's verdicts (refusal or None) on an unsigned release and on a signed one
    stamped ``offset_s`` [s] from its receive time."""
    from hump_predictor.bags.typestore import message_factory
    from hump_predictor.interface import RELEASE_TYPE, to_message
    from hump_predictor.security.checks import Signer, Verifier
    from hump_predictor.security.endpoints import node_policy
    from hump_predictor.security.keys import NO_KEYS, generate

    def auth_verdicts(config: PredictorConfig) -> object:
        key = generate("yard", "k")
        check = Verifier(NO_KEYS.add("yard", "k", key.public_bytes), node_policy(config.security))
        factory = message_factory()
        unsigned = to_message(release(1, RELEASE_S), factory)
        signed = Signer(key).message(release(2, RELEASE_S + offset_s), factory)
        return [check.check(m, RELEASE_TYPE, RELEASE_S).refusal for m in (unsigned, signed)]

    auth_verdicts.__name__ = f"auth_verdicts({offset_s:+g} s)"
    return auth_verdicts


REACH: dict[str, Reach] = {
    "yard.file": Reach(first_track_envelope, str(YARDS / "single_route.yaml")),
    "track_bearing_deg": Reach(wind_estimate, 90.0),
    "physics.gravity_mps2": Reach(release_envelope, 9.7),
    "physics.air_density_kgpm3": Reach(release_envelope, 1.4),
    "vehicle.kappa": Reach(release_envelope, 0.2),
    "vehicle.frontal_area_m2": Reach(release_envelope, 15.0),
    "vehicle.drag_coefficient": Reach(release_envelope, 2.0),
    "ensemble.samples": Reach(release_envelope, SAMPLES + 100),
    "ensemble.seed": Reach(release_envelope, 7),
    "ensemble.step_m": Reach(release_envelope, 2.0),
    "ensemble.release_speed_sigma_mps": Reach(release_envelope, 0.3),
    "ensemble.mass_sigma_pct": Reach(release_envelope, 10.0),
    "ensemble.gradient_sigma_permille": Reach(release_envelope, 1.5),
    "wind.window_s": Reach(wind_estimate, 10.0),
    "wind.stale_after_s": Reach(aging_wind_estimate, 60.0),
    "wind.future_tolerance_s": Reach(wind_estimate, 10.0),
    "wind.sigma_floor_mps": Reach(wind_estimate, 8.0),
    "wind.gust_factor": Reach(wind_estimate, 1.5),
    "wind.process_window_s": Reach(rolling_wind, 0.0),
    "wind.process_max_time_s": Reach(rolling_wind, 5.0),
    "wind.fallback_mean_mps": Reach(fallback_wind, -3.0),
    "wind.fallback_sigma_mps": Reach(fallback_wind, 3.0),
    "wind.fallback_limit_mps": Reach(fallback_wind, 5.0),
    "release.stale_after_s": Reach(release_diagnostics, 1000.0),
    "release.future_tolerance_s": Reach(admission(+10.0), 30.0),
    "release.max_age_s": Reach(admission(-100.0), 0.0),
    "release.history": Reach(measurement_matching, 8),
    "security.require_authentication": Reach(authentication(0.0), False),
    "security.max_age_s": Reach(authentication(-200.0), 600.0),
    "security.future_tolerance_s": Reach(authentication(+10.0), 30.0),
    "decision.max_coupling_speed_mps": Reach(overspeed_probability, 3.0),
    "decision.max_overspeed_probability": Reach(decision_flags, 0.9),
    "decision.max_stall_probability": Reach(near_coupling_advice, 0.5),
    "decision.min_arrival_probability": Reach(decision_flags, 0.05),
    "decision.retarder_exit_speeds_mps": Reach(
        release_envelope, [4.0, 3.0, 2.0], {"decision.advice_policy": "fixed"}
    ),
    "decision.retarder_min_exit_speed_mps": Reach(near_coupling_advice, [2.5, 2.5, 1.2]),
    "decision.retarder_max_exit_speed_mps": Reach(near_coupling_advice, [4.0, 3.5, 1.0]),
    "decision.retarder_energy_capacity_j": Reach(exit_speed_advice, [2e5, 1e5, 5e4]),
    "decision.retarder_control_sigma_mps": Reach(near_coupling_advice, [0.5, 0.5, 0.5]),
    "decision.max_cannot_reach_probability": Reach(exit_speed_advice, 0.5),
    "decision.advice_policy": Reach(near_coupling_advice, "lowest"),
    "decision.empty_window_policy": Reach(exit_speed_advice, "avoid_stall"),
    "decision.switch_throw_time_s": Reach(catch_up, 5.0),
    "decision.min_headway_s": Reach(catch_up, 600.0),
    "track.safety_margin_m": Reach(release_envelope, 20.0),
    "track.wagon_length_m": Reach(follower_coupling, 20.0),
    "track.stale_after_s": Reach(fill_flags, 50.0),
    "track.trim_after_s": Reach(follower_of_a_short_cut, 1.0),
    "track.closed_below_m": Reach(fill_flags, 500.0),
    "track.unknown_free_share": Reach(release_envelope, 0.8),
    "track.coupling_sigma_m": Reach(release_envelope, 40.0),
    "track.coupling_prior_readings": Reach(envelope_after_couplings, 0),
    "track.coupling_error_window": Reach(envelope_after_couplings, 1),
    "update.enabled": Reach(online_update, False),
    "update.detector_sigma_mps": Reach(online_update, 0.5),
    "update.model_sigma_mps": Reach(online_update, 0.3),
    "update.resistance_jitter": Reach(online_update, 0.0),
    "calibration.seasons": Reach(calibrated_seasons, [*DEFAULT_SEASONS, "monsoon"]),
    "calibration.locked": Reach(runtime_calibration_change, False),
    "calibration.active_season": Reach(release_envelope, "winter"),
    "calibration.unknown_loaded_share": Reach(unknown_cut_envelope, 0.9),
    **{name: reach for season in DEFAULT_SEASONS for name, reach in _season(season).items()},
}

# Read by the ROS node only, never by the service: covered by the DDS tests.
NODE_ONLY: dict[str, str] = {
    "autostart": "the node configures and activates itself (test/dds/test_node.py)",
    "calibration.file": "read at start-up by with_calibration_file (the node, replay --offline: "
    "test/unit/test_startup_calibration.py, test/dds/test_calibration_file.py) and expanded by "
    "an unlocked node's set_parameters into calibration.<season>.* values",
    "lifecycle.external_control": "read by the node's change_state service, which refuses "
    "external transitions when it is false (test/dds/test_security_auth.py; the autostart rule: "
    "test/unit/test_parameters.py)",
    "security.trusted_keys_file": "read at start-up by the node (node_keys: "
    "test/unit/test_auth.py) and by replay --offline; its keys verify the inputs "
    "(test/dds/test_security_auth.py)",
    "security.signing_key_file": "read at start-up by the node, which signs every envelope "
    "with it (test/dds/test_security_auth.py: the display verifies them)",
}


# -- the test ------------------------------------------------------------------------------


def test_every_parameter_has_a_probe() -> None:
    table = parameter_table()
    missing = sorted(set(table) - set(REACH) - set(NODE_ONLY))
    assert not missing, f"declared but not probed (is anything reading them?): {missing}"
    assert not set(REACH) & set(NODE_ONLY)
    assert not {n for n in NODE_ONLY if table[n].kind.numeric}, "numbers need a probe"
    assert set(REACH) | set(NODE_ONLY) == set(table)  # no probe for an undeclared name


@pytest.mark.parametrize("name", sorted(REACH))
def test_perturbing_a_parameter_changes_what_it_documents(name: str) -> None:
    reach = REACH[name]
    spec = parameter_table()[name]
    assert check_value(spec, reach.value) != check_value(spec, BASE[name]), "not a perturbation"
    base = PredictorConfig.from_parameters({**BASE, **reach.setting})
    perturbed = PredictorConfig.from_parameters({**BASE, **reach.setting, name: reach.value})
    before, after = reach.probe(base), reach.probe(perturbed)
    assert _same(reach.probe(base), before), "the probe is not deterministic"
    assert not _same(before, after), (
        f"{name}: {BASE[name]!r} -> {reach.value!r} leaves {reach.probe.__name__} unchanged"
    )


def _same(a: object, b: object) -> bool:
    """Equal, field by field and element by element, NaN equal to NaN."""
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(
            _same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a)
        )
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return False
        if x.dtype.kind == "f" and y.dtype.kind == "f":
            return bool(np.array_equal(x, y, equal_nan=True))
        return bool(np.array_equal(x, y))
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def test_the_numeric_parameters_are_perturbed_within_their_ranges() -> None:
    table = parameter_table()
    for name, reach in REACH.items():
        spec = table[name]
        if spec.kind in (Kind.INT, Kind.FLOAT, Kind.FLOAT_ARRAY):
            check_value(spec, reach.value)  # raises outside the declared range
