"""The dashboard's model of the yard, built from the messages as core values.

:class:`YardState` takes every release, envelope, detector reading, wind sample, occupancy
report and diagnostics status the node's topics carry, and keeps what the page shows: the
recent cuts (each with its release, its release-time envelope, its detector readings and the
envelopes updated after them, and its outcome), the wind, the track fill, the diagnostics by
part, and the calibration in force.  Each ``on_*`` method returns the *patches* to push to the
browsers: plain JSON-able dicts (``{"type": "cut", "cut": {...}}``, ...); :meth:`YardState.
snapshot` is the whole state for a browser that (re)connects.  Every number is in SI units
with its unit in the key (``_mps``, ``_m``, ``_s``, ``_kg``); NaN and infinities become
``None`` (JSON has none), with a separate flag where the infinity means something.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from hump_predictor.physics.inputs import Loading
from hump_predictor.physics.yard import COUPLING_POINT
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample

MAX_CUTS = 500
"""Cuts kept for the recent-cuts table (the oldest are dropped first) [-]."""

FLAG_WORDS = {
    Status.WIND_STALE: "wind reading stale",
    Status.WIND_MISSING: "no wind reading: fallback wind used",
    Status.UPDATED_FROM_MEASUREMENT: "updated from a detector",
    Status.CATCH_UP_RISK: "may catch up with the cut ahead",
    Status.OVERSPEED_RISK: "may couple too fast",
    Status.STALL_RISK: "may stop short",
    Status.LOW_ARRIVAL_PROBABILITY: "may not reach its coupling point",
    Status.LOADING_UNKNOWN_PRIOR: "loading unknown: prior used",
    Status.OVERRIDE_APPLIED: "area or drag overridden",
    Status.TRACK_FILL_STALE: "track fill report stale",
    Status.TRACK_FILL_UNKNOWN: "no track fill report: default free length",
    Status.NO_FEASIBLE_EXIT_SPEED: "no exit speed meets both bounds",
    Status.RETARDER_CANNOT_REACH: "a retarder cannot bring it to its advice",
}
"""Each status bit in the words a yard operator reads."""

# Bits that are a hazard or a doubt (the page marks them); the rest only inform.
WARNING_FLAGS = (
    Status.WIND_STALE
    | Status.WIND_MISSING
    | Status.CATCH_UP_RISK
    | Status.OVERSPEED_RISK
    | Status.STALL_RISK
    | Status.LOW_ARRIVAL_PROBABILITY
    | Status.TRACK_FILL_STALE
    | Status.TRACK_FILL_UNKNOWN
    | Status.NO_FEASIBLE_EXIT_SPEED
    | Status.RETARDER_CANNOT_REACH
)

DIAGNOSTIC_PREFIX = "hump_predictor: "
"""The node names its statuses '<node>: <part>'."""


def flag_words(status: int) -> list[str]:
    """The set bits of ``status`` in words, in bit order (unknown bits by number)."""
    words = [FLAG_WORDS[f] for f in FLAG_WORDS if status & f]
    known = 0
    for f in FLAG_WORDS:
        known |= int(f)
    rest = int(status) & ~known
    words += [f"status bit {b}" for b in range(16) if rest & (1 << b)]
    return words


def number(value: float) -> float | None:
    """A float for JSON: None for NaN and infinities."""
    value = float(value)
    return value if math.isfinite(value) else None


def numbers(values: Iterable[float]) -> list[float | None]:
    """A float array for JSON (see :func:`number`)."""
    return [number(v) for v in np.asarray(values, dtype=float).ravel()]


def envelope_view(env: Envelope) -> dict[str, Any]:
    """An envelope as the page draws it: arrays along the route, flags in words."""
    advice = env.advice
    return {
        "cut_id": env.cut_id,
        "stamp_s": number(env.stamp_s),
        "track": env.destination_track,
        "chainage_name": list(env.chainage_name),
        "chainage_m": numbers(env.chainage_m),
        "speed_p05_mps": numbers(env.speed_mps[0]),
        "speed_p50_mps": numbers(env.speed_mps[1]),
        "speed_p95_mps": numbers(env.speed_mps[2]),
        "time_p05_s": numbers(env.time_s[0]),
        "time_p50_s": numbers(env.time_s[1]),
        "time_p95_s": numbers(env.time_s[2]),
        "arrival_probability": numbers(env.arrival_probability),
        "coupling_chainage_m": number(env.coupling_chainage_m),
        "coupling_speed_limit_mps": number(env.coupling_speed_limit_mps),
        "coupling_overspeed_probability": number(env.coupling_overspeed_probability),
        "wind_along_track_mps": number(env.wind_along_track_mps),
        "catch_up_switch": env.catch_up_switch,
        "catch_up_gap_p05_s": number(env.catch_up_gap_p05_s),
        "catch_up_blocked": bool(env.catch_up_gap_p05_s == -math.inf),
        "season": env.season,
        "calibration_id": env.calibration_id,
        "samples": int(env.samples),
        "status": int(env.status),
        "warning": bool(env.status & WARNING_FLAGS),
        "flags": flag_words(int(env.status)),
        "advice": {
            "name": list(advice.name),
            "chainage_m": numbers(advice.chainage_m),
            "advice_mps": numbers(advice.advice_mps),
            "low_mps": numbers(advice.low_mps),
            "high_mps": numbers(advice.high_mps),
            "energy_p50_j": numbers(advice.energy_p50_j),
            "energy_p95_j": numbers(advice.energy_p95_j),
        },
    }


@dataclass
class CutView:
    """What the page knows of one cut.

    Attributes
    ----------
    cut_id : str
    release : Release or None
        The latest release event of the cut (a re-route replaces it).
    envelope : Envelope or None
        The release-time envelope (the latest one not updated from a measurement).
    updates : list of Envelope
        The envelopes updated from detector readings since, in order.
    readings : list of dict
        Detector readings: ``detector``, ``chainage_m`` [m], ``speed_mps`` [m/s],
        ``stamp_s`` [s since epoch], and the release-time band there, ``p05_mps``,
        ``p50_mps``, ``p95_mps`` [m/s] (None without an envelope).
    """

    cut_id: str
    release: Release | None = None
    envelope: Envelope | None = None
    updates: list[Envelope] = field(default_factory=list)
    readings: list[dict[str, Any]] = field(default_factory=list)

    def view(self) -> dict[str, Any]:
        """The cut as the page shows it (a table row, a chart, a marker on the yard)."""
        r = self.release
        env = self.envelope
        outcome = next(
            (x["speed_mps"] for x in reversed(self.readings) if x["detector"] == COUPLING_POINT),
            None,
        )
        loading = None if r is None else r.loading
        return {
            "cut_id": self.cut_id,
            "track": (env.destination_track if env else "") or (r.destination_track if r else ""),
            "loading": (
                loading.label
                if isinstance(loading, Loading)
                else None
                if loading is None
                else f"loading_state {loading}"
            ),
            "mass_kg": None if r is None else number(r.mass_kg),
            "wagon_count": None if r is None else int(r.wagon_count),
            "release_speed_mps": None if r is None else number(r.speed_mps),
            "released_s": number(env.stamp_s if env else r.stamp_s if r else math.nan),
            "envelope": None if env is None else envelope_view(env),
            "update": None if not self.updates else envelope_view(self.updates[-1]),
            "update_count": len(self.updates),
            "readings": list(self.readings),
            "outcome_mps": outcome,
        }


@dataclass
class YardState:
    """The page's model: recent cuts, wind, track fill, diagnostics, calibration.

    Parameters
    ----------
    layout : dict
        The yard drawing (:func:`hump_predictor.dashboard.layout.yard_layout`).
    mode : str
        ``live`` or ``bag``.
    max_cuts : int
        Cuts kept [-].
    """

    layout: dict[str, Any]
    mode: str = "live"
    max_cuts: int = MAX_CUTS
    now_s: float = math.nan
    cuts: OrderedDict[str, CutView] = field(default_factory=OrderedDict)
    wind_sample: WindSample | None = None
    occupancy: dict[str, Occupancy] = field(default_factory=dict)
    diagnostics: dict[str, dict[str, Any]] = field(default_factory=dict)
    verification: str = "not verified: no trusted keys"
    refused: dict[str, int] = field(default_factory=dict)

    # -- inputs ------------------------------------------------------------------------------
    def _cut(self, cut_id: str) -> CutView:
        cut = self.cuts.get(cut_id)
        if cut is None:
            cut = self.cuts[cut_id] = CutView(cut_id)
            while len(self.cuts) > self.max_cuts:
                self.cuts.popitem(last=False)
        return cut

    def _tick(self, now_s: float) -> None:
        if math.isfinite(now_s):
            self.now_s = now_s

    def on_release(self, release: Release, now_s: float) -> list[dict[str, Any]]:
        """A release event; ``now_s`` is its receive time [s since epoch]."""
        self._tick(now_s)
        cut = self._cut(release.cut_id)
        cut.release = release
        return [self._cut_patch(cut)]

    def on_envelope(self, env: Envelope, now_s: float) -> list[dict[str, Any]]:
        """An envelope: a release-time one replaces the cut's, an updated one is appended."""
        self._tick(now_s)
        cut = self._cut(env.cut_id)
        if env.status & Status.UPDATED_FROM_MEASUREMENT and cut.envelope is not None:
            cut.updates.append(env)
        else:
            cut.envelope = env
            cut.updates = []
        return [self._cut_patch(cut), self._yard_patch()]

    def on_measurement(self, m: Measurement, now_s: float) -> list[dict[str, Any]]:
        """A detector reading, placed against the cut's release-time band."""
        self._tick(now_s)
        cut = self._cut(m.cut_id)
        band: list[float | None] = [None, None, None]
        env = cut.envelope
        if env is not None and env.chainage_m.size:
            band = [
                number(np.interp(m.chainage_m, env.chainage_m, env.speed_mps[i])) for i in range(3)
            ]
        cut.readings.append(
            {
                "detector": m.detector_id,
                "chainage_m": number(m.chainage_m),
                "speed_mps": number(m.speed_mps),
                "stamp_s": number(m.stamp_s),
                "p05_mps": band[0],
                "p50_mps": band[1],
                "p95_mps": band[2],
            }
        )
        return [self._cut_patch(cut)]

    def on_wind(self, sample: WindSample, now_s: float) -> list[dict[str, Any]]:
        """An anemometer sample."""
        self._tick(now_s)
        self.wind_sample = sample
        return [self._yard_patch()]

    def on_occupancy(self, occ: Occupancy, now_s: float) -> list[dict[str, Any]]:
        """A track's occupancy report."""
        self._tick(now_s)
        self.occupancy[occ.track] = occ
        return [self._yard_patch()]

    def on_diagnostics(
        self,
        statuses: Iterable[tuple[str, str, str, Mapping[str, str]]],
        now_s: float,
    ) -> list[dict[str, Any]]:
        """Diagnostic statuses ``(name, level, message, values)``, level OK/WARN/ERROR/STALE.

        The node's own statuses (named ``hump_predictor: <part>``) are kept by part.
        """
        self._tick(now_s)
        for name, level, message, values in statuses:
            part = name.removeprefix(DIAGNOSTIC_PREFIX)
            self.diagnostics[part] = {
                "level": level,
                "message": message,
                "values": dict(values),
                "stamp_s": number(now_s),
            }
        return [self._yard_patch()]

    def on_refused(self, cut_id: str, reason: str, now_s: float) -> list[dict[str, Any]]:
        """An envelope that failed the display's verification: counted by reason, not shown."""
        self._tick(now_s)
        self.refused[reason] = self.refused.get(reason, 0) + 1
        return [self._yard_patch()]

    def on_clock(self, now_s: float) -> list[dict[str, Any]]:
        """The clock alone moved (bag playback)."""
        self._tick(now_s)
        return [{"type": "clock", "now_s": number(self.now_s)}]

    # -- views -------------------------------------------------------------------------------
    def _cut_patch(self, cut: CutView) -> dict[str, Any]:
        return {"type": "cut", "now_s": number(self.now_s), "cut": cut.view()}

    def _latest_envelope(self) -> Envelope | None:
        for cut in reversed(self.cuts.values()):
            if cut.envelope is not None:
                return cut.updates[-1] if cut.updates else cut.envelope
        return None

    def wind_view(self) -> dict[str, Any]:
        """The wind panel: the node's wind status when its diagnostics are there, else what
        the latest envelope says; plus the latest anemometer sample."""
        diag = self.diagnostics.get("wind")
        view: dict[str, Any]
        if diag is not None:
            v = diag["values"]
            view = {
                "source": "node diagnostics",
                "level": diag["level"],
                "status": v.get("status", ""),
                "along_track_mps": _float(v.get("along_track_mps")),
                "sigma_mps": _float(v.get("sigma_mps")),
                "age_s": _float(v.get("age_s")),
            }
        else:
            env = self._latest_envelope()
            status = Status(0) if env is None else env.status
            doubtful = status & (Status.WIND_STALE | Status.WIND_MISSING)
            view = {
                "source": "latest envelope" if env is not None else "none yet",
                "level": "WARN" if doubtful else "OK" if env is not None else "STALE",
                "status": (
                    "missing"
                    if status & Status.WIND_MISSING
                    else "stale"
                    if status & Status.WIND_STALE
                    else "ok"
                    if env is not None
                    else "no data"
                ),
                "along_track_mps": None if env is None else number(env.wind_along_track_mps),
                "sigma_mps": None,
                "age_s": None,
            }
        s = self.wind_sample
        view["sample"] = (
            None
            if s is None
            else {
                "anemometer_id": s.anemometer_id,
                "speed_mps": number(s.speed_mps),
                "direction_from_deg": number(s.direction_from_deg),
                "gust_mps": number(s.gust_mps),
                "stamp_s": number(s.stamp_s),
            }
        )
        return view

    def tracks_view(self) -> dict[str, dict[str, Any]]:
        """Each track's fill: free length [m] (the node's estimate when its diagnostics are
        there, else the last occupancy report), its status, and its usable length [m]."""
        values = self.diagnostics.get("tracks", {}).get("values", {})
        out = {}
        for track, geo in self.layout["tracks"].items():
            occ = self.occupancy.get(track)
            free = _float(values.get(f"{track}.free_length_m"))
            source = "node estimate"
            if free is None and occ is not None:
                free, source = number(occ.free_length_m), "occupancy report"
            out[track] = {
                "usable_m": geo["end_m"] - geo["clearance_m"],
                "free_length_m": free,
                "source": source if free is not None else "unknown",
                "status": values.get(f"{track}.status", "ok" if occ is not None else "unknown"),
                "pending_cuts": int(values.get(f"{track}.pending_cuts", "0")),
                "wagons_standing": None if occ is None else int(occ.wagons_standing),
            }
        return out

    def metrics_view(self) -> list[dict[str, Any]]:
        """The node's running validation metrics, one row per scored class."""
        values = self.diagnostics.get("validation", {}).get("values", {})
        classes = sorted({k.rsplit(".", 1)[0] for k in values if k.endswith(".n")})
        return [
            {
                "class": c,
                "n": int(values[f"{c}.n"]),
                "coverage": _float(values.get(f"{c}.coverage_p05_p95")),
                "bias_mps": _float(values.get(f"{c}.bias_mps")),
                "mae_mps": _float(values.get(f"{c}.mae_mps")),
                "rmse_mps": _float(values.get(f"{c}.rmse_mps")),
            }
            for c in classes
        ]

    def calibration_view(self) -> dict[str, Any]:
        """The season and calibration in force: the node's, else the latest envelope's."""
        values = self.diagnostics.get("calibration", {}).get("values")
        if values:
            return {
                "season": values.get("season", ""),
                "calibration_id": values.get("calibration_id", ""),
                "source": "node diagnostics",
            }
        env = self._latest_envelope()
        if env is None:
            return {"season": "", "calibration_id": "", "source": "none yet"}
        return {
            "season": env.season,
            "calibration_id": env.calibration_id,
            "source": "latest envelope",
        }

    def _yard_patch(self) -> dict[str, Any]:
        return {
            "type": "yard",
            "now_s": number(self.now_s),
            "wind": self.wind_view(),
            "tracks": self.tracks_view(),
            "diagnostics": {
                k: {"level": v["level"], "message": v["message"]}
                for k, v in sorted(self.diagnostics.items())
            },
            "metrics": self.metrics_view(),
            "calibration": self.calibration_view(),
            "verification": {
                "mode": self.verification,
                "refused": dict(sorted(self.refused.items())),
            },
        }

    def snapshot(self) -> dict[str, Any]:
        """The whole state, for a browser that (re)connects or after a seek."""
        return {
            "type": "snapshot",
            "mode": self.mode,
            "now_s": number(self.now_s),
            "layout": self.layout,
            "cuts": [c.view() for c in self.cuts.values()],
            "yard": self._yard_patch(),
        }


def _float(text: str | None) -> float | None:
    """A diagnostics value [its unit] as a float; None when absent or not a finite number."""
    if text is None:
        return None
    try:
        return number(float(text))
    except ValueError:
        return None
