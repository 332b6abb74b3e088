"""The demo's display of the advice, its risk flags and its tally (no DDS needed)."""

from __future__ import annotations

import math

import numpy as np

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.ros import demo
from hump_predictor.service.envelope import Envelope, RetarderAdvice, Status

CONFIG = PredictorConfig.from_parameters(defaults())


def _envelope(advice: RetarderAdvice, status: Status = Status.OK) -> Envelope:
    k = 2
    return Envelope(
        cut_id="C1",
        stamp_s=0.0,
        chainage_name=("master_retarder", "coupling_point"),
        chainage_m=np.array([60.0, 500.0]),
        speed_mps=np.ones((3, k)),
        time_s=np.ones((3, k)),
        energy_j=np.ones((3, k)),
        arrival_probability=np.ones(k),
        wind_along_track_mps=0.0,
        coupling_speed_limit_mps=1.5,
        coupling_overspeed_probability=0.0,
        retarder_energy_p50_j=0.0,
        retarder_energy_p95_j=0.0,
        catch_up_gap_p05_s=math.nan,
        season="summer",
        calibration_id="x",
        samples=10,
        status=status,
        advice=advice,
    )


def test_the_advice_line_shows_each_retarder_its_advice_and_window() -> None:
    advice = RetarderAdvice(
        name=("master_retarder", "track_retarder_4"),
        chainage_m=np.array([60.0, 345.0]),
        advice_mps=np.array([4.2, 1.3]),
        low_mps=np.array([3.1, math.nan]),
        high_mps=np.array([4.6, math.nan]),
        energy_p50_j=np.zeros(2),
        energy_p95_j=np.zeros(2),
    )
    line = demo.format_advice(_envelope(advice))
    assert "master_retarder 4.20 (3.10-4.60)" in line
    assert "track_retarder_4 1.30 (no window)" in line
    assert demo.format_advice(_envelope(RetarderAdvice())).endswith("none")


def test_only_risk_bits_put_a_cut_at_risk() -> None:
    notes = Status.UPDATED_FROM_MEASUREMENT | Status.TRACK_FILL_UNKNOWN
    line = demo.format_flags(notes, "after the readings")
    assert line.startswith("  no risk after the readings") and "notes:" in line
    risky = notes | Status.NO_FEASIBLE_EXIT_SPEED
    line = demo.format_flags(risky, "after the readings")
    assert line.startswith("  AT RISK after the readings: no exit speed keeps it")
    # every risk bit has words, and the advice's two bits are risks
    assert Status.NO_FEASIBLE_EXIT_SPEED & demo.RISK and Status.RETARDER_CANNOT_REACH & demo.RISK
    assert all(flag in demo.FLAG_WORDS for flag in Status if flag and flag & demo.RISK)


def test_the_tally_counts_outcomes_against_the_final_flags() -> None:
    tally = demo.Tally(
        flagged={"A": True, "B": False, "C": True},
        outcome={"A": "overspeed", "B": "ok", "C": "stopped", "D": "ok"},
    )
    line = tally.line(1.5)
    assert "4 cuts done: 3 coupled, 1 above 1.5 m/s, 1 stopped short" in line
    assert "flagged at their final advice: 2 cuts, 2 of the 2 that went wrong" in line


def test_the_final_advice_is_the_one_after_the_last_detector_before_the_last_retarder() -> None:
    route = CONFIG.yard.route("4")
    assert demo.final_detector(route) == "track_radar_4"
    for track in CONFIG.yard.tracks:
        name = demo.final_detector(CONFIG.yard.route(track))
        point = CONFIG.yard.route(track).point(name)
        assert point.chainage_m < CONFIG.yard.route(track).retarders[-1].chainage_m
