"""Diagnostics content: the service's state as named statuses with string values.

The ROS adapter turns these reports into ``diagnostic_msgs/DiagnosticArray`` unchanged; the
offline replay prints them.  Levels are ``OK``, ``WARN``, ``ERROR`` and ``STALE``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from hump_predictor.params.season import SeasonCalibration
from hump_predictor.service.metrics import RunningMetrics
from hump_predictor.service.track_fill import FillEstimate, FillStatus
from hump_predictor.service.wind import WindEstimate, WindStatus


@dataclass(frozen=True)
class DiagnosticReport:
    """One diagnostic status: ``level`` is OK, WARN, ERROR or STALE."""

    name: str
    level: str
    message: str
    values: dict[str, str]


@dataclass(frozen=True)
class ReleaseActivity:
    """When the release stream last did something notable.

    Attributes
    ----------
    start_s : float
        Time the service started [s since the epoch].
    last_release_s : float
        Receive time of the last accepted release [s since the epoch]; -inf before one.
    last_gap_s : float
        Receive time of the last release after a sequence gap [s since the epoch]; -inf if none.
    last_failure : (float, str) or None
        Time [s since the epoch] and description of the last release without an envelope.
    """

    start_s: float
    last_release_s: float
    last_gap_s: float
    last_failure: tuple[float, str] | None


def diagnostic_reports(
    now_s: float,
    counters: Mapping[str, int],
    wind: WindEstimate,
    activity: ReleaseActivity,
    horizon_s: float,
    metrics: Mapping[tuple[str, str], RunningMetrics],
    active: SeasonCalibration,
    group_metrics: Mapping[str, RunningMetrics],
    tracks: Mapping[str, FillEstimate],
) -> list[DiagnosticReport]:
    """Wind, release, track, calibration and validation statuses at ``now_s``.

    Parameters
    ----------
    now_s : float
        The time of the report [s since the epoch].
    counters : mapping of str to int
        Event counters by key (``releases_received``, ``wind_rejected.<reason>``, ...).
    wind : WindEstimate
        The wind estimate at ``now_s``.
    activity : ReleaseActivity
    horizon_s : float
        How long a release silence, a sequence gap or a failure stays reported [s].
    metrics : mapping of (loading, season) to RunningMetrics
    active : SeasonCalibration
        The calibration in force.
    group_metrics : mapping of str to RunningMetrics
        Scores by route group (the group retarder a route passes).
    tracks : mapping of str to FillEstimate
        Each track's fill now.
    """
    counts = {k: str(v) for k, v in sorted(counters.items())}
    wind_level = "OK" if wind.status is WindStatus.OK else "WARN"
    wind_values = {
        "status": wind.status.value,
        "along_track_mps": f"{wind.mean_mps:.2f}",
        "sigma_mps": f"{wind.sigma_mps:.2f}",
        "samples": str(wind.samples),
        "age_s": f"{wind.age_s:.1f}",
    }
    wind_values.update({k: v for k, v in counts.items() if k.startswith("wind_")})
    silent_since = max(activity.last_release_s, activity.start_s)
    level, message = "OK", "predicting"
    if now_s - silent_since > horizon_s:
        level, message = "STALE", f"no release for {now_s - silent_since:.0f} s"
    if now_s - activity.last_gap_s <= horizon_s:
        level, message = "WARN", "gap in release sequence"
    failure = activity.last_failure
    if failure and now_s - failure[0] <= horizon_s:
        level, message = "ERROR", f"no envelope for {failure[1]}"
    release_values = {k: v for k, v in counts.items() if not k.startswith("wind_")}
    scores: dict[str, str] = {}
    named = [(f"{season}.{loading}", m) for (loading, season), m in sorted(metrics.items())]
    named += [(f"group.{group}", m) for group, m in sorted(group_metrics.items())]
    for prefix, m in named:
        scores.update(
            {
                f"{prefix}.n": str(m.count),
                f"{prefix}.bias_mps": f"{m.bias_mps:.4f}",
                f"{prefix}.mae_mps": f"{m.mae_mps:.4f}",
                f"{prefix}.rmse_mps": f"{m.rmse_mps:.4f}",
                f"{prefix}.coverage_p05_p95": f"{m.coverage:.3f}",
                f"{prefix}.crps_mps": f"{m.crps_mps:.4f}",
                f"{prefix}.pit_counts": " ".join(str(c) for c in m.pit_counts),
                f"{prefix}.pit_uniformity_p": f"{m.uniformity().p_value:.4f}",
            }
        )
        for detector, d in sorted(m.by_detector.items()):
            scores[f"{prefix}.detector.{detector}.readings"] = str(d.count)
            scores[f"{prefix}.detector.{detector}.coverage_p05_p95"] = f"{d.coverage:.3f}"
    track_values: dict[str, str] = {}
    for track, fill in tracks.items():
        track_values.update(
            {
                f"{track}.free_length_m": f"{fill.free_length_m:.1f}",
                f"{track}.status": fill.status.value,
                f"{track}.age_s": f"{fill.age_s:.1f}",
                f"{track}.pending_cuts": str(fill.pending_cuts),
            }
        )
    track_values.update({k: v for k, v in counts.items() if k.startswith("occupancy_")})
    doubtful = [t for t, fill in tracks.items() if fill.status is not FillStatus.OK]
    track_level = "WARN" if doubtful else "OK"
    track_message = f"fill stale or unknown: {', '.join(doubtful)}" if doubtful else "tracks"
    release_values = {k: v for k, v in release_values.items() if not k.startswith("occupancy_")}
    return [
        DiagnosticReport("wind", wind_level, f"wind {wind.status.value}", wind_values),
        DiagnosticReport("releases", level, message, release_values),
        DiagnosticReport("tracks", track_level, track_message, track_values),
        DiagnosticReport(
            "calibration",
            "OK",
            f"season {active.season}",
            {"season": active.season, "calibration_id": active.calibration_id},
        ),
        DiagnosticReport("validation", *_validation_status(named, len(metrics)), scores),
    ]


#: Readings a class needs before its PIT's uniformity is judged (50 per bin at 250).
PIT_JUDGED_AFTER = 250
PIT_REJECTED_P = 0.01


def _validation_status(named: list[tuple[str, RunningMetrics]], classes: int) -> tuple[str, str]:
    """The validation level and message: WARN while a class or group with enough
    readings has a PIT histogram that a chi-square test rejects as uniform at 1 %."""
    rejected = [
        prefix
        for prefix, m in named
        if m.scored >= PIT_JUDGED_AFTER and m.uniformity().p_value < PIT_REJECTED_P
    ]
    if rejected:
        return "WARN", f"PIT not uniform (p < {PIT_REJECTED_P}): {', '.join(rejected)}"
    return "OK", f"{classes} classes scored"


def security_report(
    counters: Mapping[str, int], require_authentication: bool, signs_envelopes: bool
) -> DiagnosticReport:
    """The authentication status: counts by decision, WARN in the unauthenticated mode.

    Parameters
    ----------
    counters : mapping of str to int
        The verifier's counters (``auth_accepted``, ``auth_refused.<reason>``,
        ``unauthenticated_accepted``, ``auth_sequence_gaps``, ...).
    require_authentication : bool
        Input messages without an authentication code are refused.
    signs_envelopes : bool
        The node signs its envelopes.
    """
    values = {k: str(v) for k, v in sorted(counters.items())}
    values["require_authentication"] = str(require_authentication).lower()
    values["signs_envelopes"] = str(signs_envelopes).lower()
    refused = sum(v for k, v in counters.items() if k.startswith("auth_refused."))
    if not require_authentication:
        accepted = counters.get("unauthenticated_accepted", 0)
        message = (
            f"unauthenticated messages accepted ({accepted} so far): "
            "security.require_authentication is false"
        )
        return DiagnosticReport("security", "WARN", message, values)
    return DiagnosticReport("security", "OK", f"authenticated; {refused} refused", values)
