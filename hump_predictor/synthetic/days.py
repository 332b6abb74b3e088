"""Synthetic recorded yard days: :func:`synth_days` makes them, :func:`synth_bag` writes a
rosbag2 bag and its truth.

Each day is one :func:`hump_predictor.synthetic.generator.generate_stream` in a wind regime
of its own, on the yard of the configuration given (the embedded default yard otherwise):
releases to the yard's tracks (some re-routed), detector speeds on every route, and the
tracks' occupancy reports.  The bag holds what a recorder beside the node would have
recorded, every message at its stamp, and the truth sidecar (JSON lines) what really happened
to each cut.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hump_predictor.bags.records import DEFAULT_TOPICS, Record, canonical_topic
from hump_predictor.bags.writer import check_new_path, write_bag
from hump_predictor.checks import InputError, in_range
from hump_predictor.interface import INPUT_ROLES, MAX_STAMP_SEC, TYPE_ROLES, msgtype_of, stamp_ns
from hump_predictor.params.config import PredictorConfig
from hump_predictor.service.events import Measurement, Release
from hump_predictor.synthetic.generator import (
    SEASONS,
    Event,
    WindModel,
    generate_stream,
    write_jsonl,
)

SECONDS_PER_DAY = 86_400.0
DEFAULT_START_S = 1_767_592_800.0
"""Start of the first synthetic day: 2026-01-05 06:00:00 UTC [s since epoch]."""

WIND_REGIMES: dict[str, WindModel] = {
    "calm": WindModel(mean_speed_mps=1.5, speed_std_mps=0.7, turbulence_std_mps=0.4),
    "breezy": WindModel(mean_speed_mps=6.0, speed_std_mps=2.0, turbulence_std_mps=0.9),
    "windy": WindModel(mean_speed_mps=12.0, speed_std_mps=3.0, turbulence_std_mps=1.8),
}
"""Illustrative wind regimes of a synthetic day, drawn per day with a wind direction: the
turbulence is about 15 % of the mean speed (a turbulence intensity typical near the ground),
and gusts, the turning direction and the slow drift come on top (see ``WindModel``)."""
WIND_REGIME_WEIGHTS = (0.3, 0.5, 0.2)


@dataclass(frozen=True)
class SynthResult:
    """What :func:`synth_bag` wrote.

    Attributes
    ----------
    bag, truth : Path
        The bag directory and its truth sidecar (JSON lines, one record per cut).
    days : int
    wind, releases, measurements, occupancy : int
        Messages per input topic (releases: re-routes included).
    start_ns, end_ns : int
        First and last receive time [ns since epoch].
    """

    bag: Path
    truth: Path
    days: int
    wind: int
    releases: int
    measurements: int
    occupancy: int
    start_ns: int
    end_ns: int


@dataclass(frozen=True)
class SynthDays:
    """Synthetic yard days, in memory.

    Attributes
    ----------
    events : list of Event
        Every day's events in time order, cut ids made unique over the days (``D01-C0001``)
        and sequence numbers running on across days, as one release source counts.
    truth : list of dict
        The truth sidecar's records, one per cut (see :func:`synth_bag`).
    """

    events: list[Event]
    truth: list[dict[str, object]]


def truth_path_for(bag: str | Path) -> Path:
    """The truth sidecar of a synthetic bag: ``<bag>.truth.jsonl`` next to the directory."""
    bag = Path(bag)
    return bag.with_name(bag.name + ".truth.jsonl")


def _day_plan(seed: int, day: int) -> tuple[int, str, float]:
    rng = np.random.default_rng([seed, day])
    day_seed = int(rng.integers(0, 2**31 - 1))
    regime = str(rng.choice(list(WIND_REGIMES), p=WIND_REGIME_WEIGHTS))
    direction = float(rng.uniform(0.0, 360.0))
    return day_seed, regime, direction


def synth_days(
    *,
    days: int = 1,
    seasons: Sequence[str] = ("summer",),
    seed: int = 0,
    duration_s: float = 3600.0,
    start_s: float = DEFAULT_START_S,
    release_interval_s: float = 20.0,
    config: PredictorConfig | None = None,
    track_bearing_deg: float = 180.0,
) -> SynthDays:
    """Synthetic yard days, as :func:`synth_bag` records them (see there for the arguments)."""
    if isinstance(days, bool) or not isinstance(days, int) or not 1 <= days <= 366:
        raise InputError("days", days, "-", "an integer in [1, 366]")
    seasons = list(seasons)
    if not seasons or any(s not in SEASONS for s in seasons):
        raise InputError("seasons", seasons, "-", f"a non-empty list of {list(SEASONS)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError("seed", seed, "-", "a non-negative integer")
    in_range("duration_s", duration_s, "s", 0.0, SECONDS_PER_DAY, low_open=True)
    in_range("start_s", start_s, "s", 0.0, MAX_STAMP_SEC - days * SECONDS_PER_DAY)
    interval = in_range("release_interval_s", release_interval_s, "s", 0.0, 3600.0, low_open=True)
    events: list[Event] = []
    truth: list[dict[str, object]] = []
    sequence = 0
    for day in range(days):
        day_seed, regime, direction = _day_plan(seed, day)
        stream = generate_stream(
            start_s + day * SECONDS_PER_DAY,
            duration_s,
            seed=day_seed,
            season=seasons[day % len(seasons)],
            track_bearing_deg=track_bearing_deg,
            release_interval_s=interval,
            release_jitter_s=min(4.0, 0.2 * interval),
            config=config,
            wind=dataclasses.replace(WIND_REGIMES[regime], direction_from_deg=direction),
        )
        rename = {t.cut_id: f"D{day + 1:02d}-{t.cut_id}" for t in stream.truth}
        first: dict[str, int] = {}  # each cut's first release event: its sequence
        for event in stream.events:
            if isinstance(event, Release):
                event = dataclasses.replace(
                    event, cut_id=rename[event.cut_id], sequence=event.sequence + sequence
                )
                first.setdefault(event.cut_id, event.sequence)
            elif isinstance(event, Measurement):
                event = dataclasses.replace(event, cut_id=rename[event.cut_id])
            events.append(event)
        for record, cut in zip(stream.truth_records(), stream.truth, strict=True):
            record.update(
                cut_id=rename[cut.cut_id],
                day=day,
                day_seed=day_seed,
                wind_regime=regime,
                sequence=first[rename[cut.cut_id]],
                release_time_ns=stamp_ns(cut.release_stamp_s),
            )
            truth.append(record)
        sequence += len(stream.releases)
    return SynthDays(events, truth)


def synth_bag(
    out: str | Path,
    *,
    days: int = 1,
    seasons: Sequence[str] = ("summer",),
    seed: int = 0,
    duration_s: float = 3600.0,
    start_s: float = DEFAULT_START_S,
    release_interval_s: float = 20.0,
    storage: str = "mcap",
    topics: Mapping[str, str] | None = None,
    config: PredictorConfig | None = None,
    track_bearing_deg: float = 180.0,
    truth_path: str | Path | None = None,
    store: Any | None = None,
) -> SynthResult:
    """Write synthetic recorded yard days to a new bag, with their truth.

    Day ``d`` (0, 1, ...) is one
    :func:`~hump_predictor.synthetic.generator.generate_stream` starting at
    ``start_s + d * 86400`` s, with season ``seasons[d % len(seasons)]``, its own seed and a
    wind regime (:data:`WIND_REGIMES`, calm/breezy/windy, and a wind direction) drawn
    from ``(seed, d)``.  Loads, wagon counts, overrides, destination tracks and re-routes,
    track fill, release-radar and detector noise and the occupancy reports are the
    generator's.  Cut ids are made unique over the days (``D01-C0001``) and sequence
    numbers run on across days, as one release source would count.  Every message is
    recorded at its stamp: ``time_ns`` = the header stamp in ns.

    Parameters
    ----------
    out : str or Path
        Bag directory to create (refused if it exists).
    days : int
        Number of days, in [1, 366].
    seasons : sequence of str
        Seasons of the days, cycled; each one of
        :data:`hump_predictor.synthetic.generator.SEASONS`.
    seed : int
        Seed of the whole recording, >= 0.
    duration_s : float
        Span of the releases per day [s], in (0, 86400].
    start_s : float
        Start of day 0 [s since epoch]; a fixed past instant by default, so a live replay
        never sends stamps in the node's future.
    release_interval_s : float
        Mean time between releases [s]; the jitter is a fifth of it, at most 4 s.
    storage : str
        ``mcap`` or ``sqlite3``.
    topics : mapping of str to str, optional
        Role (``wind``, ``release``, ``measured_speed``, ``track_occupancy``) -> topic name;
        :data:`DEFAULT_TOPICS`.
    config : PredictorConfig, optional
        The yard and its retarders (see
        :func:`~hump_predictor.synthetic.generator.generate_stream`); the defaults otherwise.
    track_bearing_deg : float
        Direction of motion [deg from north].
    truth_path : str or Path, optional
        The truth sidecar; :func:`truth_path_for` (``<out>.truth.jsonl``) by default.  One
        JSON object per cut
        (:meth:`~hump_predictor.synthetic.generator.SyntheticStream.truth_records`: its
        destination track, coupling chainage, ...) plus ``day``, ``day_seed``,
        ``wind_regime``, ``sequence`` (of its first release event) and ``release_time_ns``
        (the release's ``time_ns`` in the bag).
    store : Typestore, optional

    Returns
    -------
    SynthResult
    """
    names = dict(DEFAULT_TOPICS)
    for role, name in (topics or {}).items():
        if role not in INPUT_ROLES:
            raise InputError("topics", role, "-", f"a role of {list(INPUT_ROLES)}")
        names[role] = canonical_topic(name)
    made = synth_days(
        days=days,
        seasons=seasons,
        seed=seed,
        duration_s=duration_s,
        start_s=start_s,
        release_interval_s=release_interval_s,
        config=config,
        track_bearing_deg=track_bearing_deg,
    )
    out = check_new_path(out)
    truth = check_new_path(truth_path_for(out) if truth_path is None else truth_path, "truth_path")
    records: list[Record] = [
        (names[TYPE_ROLES[msgtype_of(event)]], stamp_ns(event.stamp_s), event)
        for event in made.events
    ]
    truth_records = made.truth
    partial = truth.with_name(f".{truth.name}.partial")
    try:
        write_jsonl(partial, truth_records)
        counts = write_bag(out, records, storage, store)
        os.replace(partial, truth)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    times = [r[1] for r in records]
    return SynthResult(
        out,
        truth,
        days,
        counts.get(names["wind"], 0),
        counts.get(names["release"], 0),
        counts.get(names["measured_speed"], 0),
        counts.get(names["track_occupancy"], 0),
        min(times, default=0),
        max(times, default=0),
    )
