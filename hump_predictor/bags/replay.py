"""Offline replay of a recorded bag through the predictor: ``hump-predictor replay BAG --offline``.

The recorded ``wind``, ``release``, ``measured_speed`` and ``track_occupancy`` messages are
fed, in receive-time order, through ONE :class:`~hump_predictor.service.predictor.Predictor`,
exactly as the node does: each message is read with the node's ``*_from_msg`` reader and
handed to ``on_wind``, ``on_release``, ``on_measurement`` or ``on_occupancy`` with
``now_s`` = its receive time.  Every envelope the
node would publish is collected: one per accepted release and, where the predictor
produces them, the envelopes updated from a measurement (``UPDATED_FROM_MEASUREMENT``).
``envelope`` messages already in the bag (a recording of a live node) are not inputs and
are skipped.

Verification: when the parameters name a ``security.trusted_keys_file``, every input message
goes through the node's checks first (:func:`hump_predictor.security.endpoints.node_policy`,
with ``now_s`` its receive time), so a recording beside the node, which holds what strangers
sent too, replays to what the node used; the refusals are counted in
:attr:`ReplayResult.security`.  Without one nothing is verified, and the summary says so.

The outputs are a new bag with the envelopes on ``/envelope`` (each at the receive time of
the message that produced it) and a CSV with one row per envelope and chainage.  No ROS is
loaded: this module and the rest of :mod:`hump_predictor.bags` are pure Python.

The same parser serves the live replay (``hump_predictor.ros.replay_live``); the command-line
tool dispatches on ``--offline``.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import time
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from hump_predictor.bags.reader import iter_raw
from hump_predictor.bags.records import DEFAULT_TOPICS, STORAGES, Record
from hump_predictor.bags.writer import check_new_path, write_bag
from hump_predictor.checks import InputError
from hump_predictor.interface import INPUT_ROLES, ROLE_TYPES
from hump_predictor.params.config import (
    PredictorConfig,
    parameters_from_file,
    with_calibration_file,
)
from hump_predictor.params.declarations import defaults
from hump_predictor.security.checks import Verifier
from hump_predictor.security.endpoints import node_policy
from hump_predictor.security.keys import load_trusted_keys
from hump_predictor.service.diagnostics import DiagnosticReport
from hump_predictor.service.envelope import Envelope, Status
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample
from hump_predictor.service.predictor import Predictor

CSV_HEADER = (
    "cut_id",
    "stamp_s",
    "season",
    "calibration_id",
    "chainage_name",
    "chainage_m",
    "speed_p05",
    "speed_p50",
    "speed_p95",
    "time_p05",
    "time_p50",
    "time_p95",
    "energy_p05",
    "energy_p50",
    "energy_p95",
    "arrival_probability",
    "status",
    "destination_track",
    "coupling_chainage_m",
)
"""Columns of the replay CSV: speeds [m/s], times [s after release], energies [J], the cut's
coupling point [m from the release point]."""


@dataclass(frozen=True)
class ReplayResult:
    """What an offline replay produced.

    Attributes
    ----------
    envelopes : list of (int, Envelope)
        Every envelope in the order the node would publish it, with the receive time
        [ns since epoch] of the message that produced it.
    counters : dict of str to int
        The predictor's counters at the end (received, rejected by reason, envelopes, ...).
    diagnostics : list of DiagnosticReport
        The predictor's diagnostics at the last receive time.
    inputs : dict of str to int
        Messages fed per role (``wind``, ``release``, ``measured_speed``,
        ``track_occupancy``).
    start_ns, end_ns : int
        First and last receive time fed [ns since epoch] (0 when nothing was fed).
    wall_s : float
        Wall time the replay took [s], output files excluded.
    out_bag, csv : Path or None
        The files written.
    rejected : dict of str to int
        The predictor's refusals by reason.
    security : dict of str to int or None
        The verifier's counters (``auth_accepted``, ``auth_refused.<reason>``, ...); None:
        not verified (no ``security.trusted_keys_file``).
    """

    envelopes: list[tuple[int, Envelope]]
    counters: dict[str, int]
    diagnostics: list[DiagnosticReport]
    inputs: dict[str, int]
    start_ns: int
    end_ns: int
    wall_s: float
    out_bag: Path | None = None
    csv: Path | None = None
    rejected: dict[str, int] = field(default_factory=dict)
    security: dict[str, int] | None = None

    @property
    def span_s(self) -> float:
        """Recorded time covered [s]."""
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def release_envelopes(self) -> list[Envelope]:
        """The envelopes predicted at release (not updated from a measurement)."""
        return [e for _, e in self.envelopes if not e.status & Status.UPDATED_FROM_MEASUREMENT]


def load_config(
    params: PredictorConfig | Mapping[str, object] | str | Path | None,
) -> PredictorConfig:
    """The configuration of a replay.

    Parameters
    ----------
    params : PredictorConfig, mapping, str, Path or None
        A configuration; dotted parameter values; a ROS 2 parameter file (the
        ``hump_predictor:`` section, as the node reads it); or None for the defaults
        (those of ``config/hump_predictor.yaml``, 10,000 samples).  Values and files are
        read as the node reads them at start-up: a ``calibration.file`` is loaded and put
        in force (:func:`~hump_predictor.params.config.with_calibration_file`).
    """
    if isinstance(params, PredictorConfig):
        return params
    if params is None:
        return PredictorConfig.from_parameters(defaults())
    if isinstance(params, Mapping):
        return PredictorConfig.from_parameters(with_calibration_file(params))
    return PredictorConfig.from_parameters(with_calibration_file(parameters_from_file(params)))


def replay_records(records: Iterable[Record], config: PredictorConfig) -> ReplayResult:
    """Feed recorded messages through one Predictor, as the node does.

    Parameters
    ----------
    records : iterable of (topic, time_ns, value)
        In receive order; WindSample, Release, Measurement and Occupancy values are fed
        with ``now_s = time_ns * 1e-9``, Envelope values are skipped.
    config : PredictorConfig

    Returns
    -------
    ReplayResult
        Without output files.
    """
    started = time.perf_counter()
    predictor: Predictor | None = None
    envelopes: list[tuple[int, Envelope]] = []
    inputs: Counter[str] = Counter()
    rejected: Counter[str] = Counter()
    first_ns = last_ns = 0  # receive times [ns] of the first and last message fed
    for _, time_ns, value in records:
        if not isinstance(value, WindSample | Release | Measurement | Occupancy):
            continue
        now_s = time_ns * 1e-9  # as the node: clock nanoseconds * 1e-9
        if predictor is None:
            predictor = Predictor(config, now_s)
            first_ns = time_ns
        last_ns = time_ns
        if isinstance(value, WindSample):
            inputs["wind"] += 1
            reason = predictor.on_wind(value, now_s)
        elif isinstance(value, Occupancy):
            inputs["track_occupancy"] += 1
            reason = predictor.on_occupancy(value, now_s)
        elif isinstance(value, Release):
            inputs["release"] += 1
            outcome = predictor.on_release(value, now_s)
            reason = outcome.rejected
            if outcome.envelope is not None:
                envelopes.append((time_ns, outcome.envelope))
        else:
            inputs["measured_speed"] += 1
            match = predictor.on_measurement(value, now_s)
            reason = match.rejected
            updated = getattr(match, "updated", None)  # the node publishes it too
            if updated is not None:
                envelopes.append((time_ns, updated))
        if reason:
            rejected[reason] += 1
    if predictor is None:
        return ReplayResult([], {}, [], dict(inputs), 0, 0, time.perf_counter() - started)
    diagnostics = predictor.diagnostics(last_ns * 1e-9)
    return ReplayResult(
        envelopes,
        dict(predictor.counters),
        diagnostics,
        dict(inputs),
        first_ns,
        last_ns,
        time.perf_counter() - started,
        rejected=dict(rejected),
    )


def _number(value: float) -> str:
    """Shortest text that reads back to the same float; empty for NaN (no sample arrived)."""
    return "" if math.isnan(value) else repr(float(value))


def write_csv(path: str | Path, envelopes: Iterable[Envelope]) -> Path:
    """Write envelopes as CSV (:data:`CSV_HEADER`), one row per envelope and chainage.

    Floats are written with full precision (``repr``); NaN (a time where no sample
    arrives) is an empty field; ``stamp_s`` is the release time [s since epoch] with 9
    decimals; ``status`` the integer bit flags.  Written to a temporary sibling and renamed,
    so a failure never leaves a partial file; an existing file is replaced.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InputError(
            "csv",
            str(path),
            "path",
            f"a path in an existing directory ({path.parent} does not exist)",
        )
    partial = path.with_name(f".{path.name}.partial")
    try:
        with open(partial, "w", newline="", encoding="utf-8") as handle:
            writer = csv.writer(handle)
            writer.writerow(CSV_HEADER)
            for env in envelopes:
                for j, name in enumerate(env.chainage_name):
                    writer.writerow(
                        [
                            env.cut_id,
                            f"{env.stamp_s:.9f}",
                            env.season,
                            env.calibration_id,
                            name,
                            _number(env.chainage_m[j]),
                            *(_number(env.speed_mps[i, j]) for i in range(3)),
                            *(_number(env.time_s[i, j]) for i in range(3)),
                            *(_number(env.energy_j[i, j]) for i in range(3)),
                            _number(env.arrival_probability[j]),
                            int(env.status),
                            env.destination_track,
                            _number(env.coupling_chainage_m),
                        ]
                    )
        os.replace(partial, path)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return path


def replay_offline(
    bag: str | Path,
    params: PredictorConfig | Mapping[str, object] | str | Path | None = None,
    *,
    out_bag: str | Path | None = None,
    csv_path: str | Path | None = None,
    storage: str = "mcap",
    topics: Mapping[str, str] | None = None,
    envelope_topic: str = DEFAULT_TOPICS["envelope"],
) -> ReplayResult:
    """Replay a recorded bag through the predictor without ROS.

    Parameters
    ----------
    bag : str or Path
        The recorded bag; it must hold messages on the ``release`` topic.
    params : PredictorConfig, mapping, str, Path or None
        See :func:`load_config`; use the parameter file the node ran with.
    out_bag : str or Path, optional
        New bag for the envelopes (refused if it exists), on ``envelope_topic``.
    csv_path : str or Path, optional
        CSV of the envelopes (:func:`write_csv`).
    storage : str
        Storage of ``out_bag``: ``mcap`` or ``sqlite3``.
    topics : mapping of str to str, optional
        Role (``wind``, ``release``, ``measured_speed``, ``track_occupancy``) -> recorded
        topic name;
        :data:`hump_predictor.bags.records.DEFAULT_TOPICS` by default.
    envelope_topic : str
        Topic of the envelopes in ``out_bag``.

    Returns
    -------
    ReplayResult
    """
    names = {role: DEFAULT_TOPICS[role] for role in INPUT_ROLES}
    for role, name in (topics or {}).items():
        if role not in INPUT_ROLES:
            raise InputError("topics", role, "-", f"a role of {list(INPUT_ROLES)}")
        names[role] = name
    if storage not in STORAGES:
        raise InputError("--storage", storage, "-", f"one of {list(STORAGES)}")
    if out_bag is not None:
        check_new_path(out_bag, "--out")  # fail before the work, not after
    config = load_config(params)
    verifier = replay_verifier(config)
    expected = {names[role]: ROLE_TYPES[role] for role in INPUT_ROLES}
    raw = iter_raw(
        bag, topics=list(names.values()), required=(names["release"],), expected=expected
    )
    records: Iterable[Record] = (
        (r.topic, r.time_ns, r.value)
        for r in raw
        if verifier is None or verifier.check(r.message, r.msgtype, r.time_ns * 1e-9).accepted
    )
    result = replay_records(records, config)
    written_bag = written_csv = None
    if out_bag is not None:
        write_bag(out_bag, ((envelope_topic, t, e) for t, e in result.envelopes), storage)
        written_bag = Path(out_bag)
    if csv_path is not None:
        written_csv = write_csv(csv_path, (e for _, e in result.envelopes))
    return ReplayResult(
        result.envelopes,
        result.counters,
        result.diagnostics,
        result.inputs,
        result.start_ns,
        result.end_ns,
        result.wall_s,
        written_bag,
        written_csv,
        result.rejected,
        None if verifier is None else dict(verifier.summary()),
    )


def replay_verifier(config: PredictorConfig) -> Verifier | None:
    """The node's checks for a replay of ``config``; None without a trusted-keys file."""
    path = config.security.trusted_keys_file
    return Verifier(load_trusted_keys(path), node_policy(config.security)) if path else None


# -- command line -------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The flags of ``hump-predictor replay`` (offline and live)."""
    parser.add_argument("bag", help="the recorded bag (directory, or .mcap/.db3 file)")
    parser.add_argument(
        "bags", nargs="*", help="with --offline: more bags, each replayed on its own"
    )
    parser.add_argument(
        "--offline",
        action="store_true",
        help="replay through the predictor in this process, without ROS",
    )
    offline = parser.add_argument_group("offline replay (--offline)")
    offline.add_argument(
        "--params",
        help="the node's parameter file (default: the defaults, as config/hump_predictor.yaml)",
    )
    offline.add_argument("--out", help="write the envelopes to this new bag (topic envelope)")
    offline.add_argument("--csv", help="write the envelopes to this CSV file")
    offline.add_argument(
        "--storage", choices=STORAGES, default="mcap", help="storage of --out (default mcap)"
    )
    cluster = offline.add_mutually_exclusive_group()
    cluster.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="replay each bag as a task on this Dask scheduler (--csv: a directory)",
    )
    cluster.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="replay each bag as a task on a local Dask cluster of N worker processes",
    )
    live = parser.add_argument_group("live replay over DDS (default)")
    pace = live.add_mutually_exclusive_group()
    pace.add_argument(
        "--rate",
        type=float,
        default=None,
        help="speed-up of the recorded timing: 1 = real time (default 1)",
    )
    pace.add_argument(
        "--fast",
        action="store_true",
        help="as fast as the node keeps up, never dropping, in recorded order",
    )
    live.add_argument(
        "--sync-node",
        default="hump_predictor",
        help="with --fast: node whose parameter service paces the replay "
        "(default hump_predictor; '' = acknowledgements and a pause only)",
    )
    live.add_argument(
        "--settle-s",
        type=float,
        default=0.02,
        help="with --fast and no sync node: pause after each message [s] (default 0.02)",
    )
    live.add_argument(
        "--wait-for-subscribers-s",
        type=float,
        default=10.0,
        help="longest wait for the subscriptions [s] (default 10)",
    )
    live.add_argument(
        "--subscribers",
        type=int,
        default=1,
        help="subscriptions to wait for on each topic (default 1: the node; "
        "2 with a recorder beside it)",
    )
    live.add_argument(
        "--ros-args",
        dest="ros_args",
        nargs=argparse.REMAINDER,
        default=None,
        help="ROS arguments to the end of the line, e.g. -r __ns:=/yard",
    )


def build_parser(prog: str = "hump-predictor replay") -> argparse.ArgumentParser:
    """The parser of ``hump-predictor replay``."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description="Replay a recorded bag: over DDS to a running "
        "hump_predictor_node (default), or --offline through the predictor, without ROS.",
    )
    add_arguments(parser)
    return parser


def run_offline(args: argparse.Namespace) -> int:
    """``replay --offline``: replay, write the outputs, print a summary; returns 0."""
    live_only = [
        flag
        for flag, given in (
            ("--rate", args.rate is not None),
            ("--fast", args.fast),
            ("--ros-args", args.ros_args),
        )
        if given
    ]
    if live_only:
        raise InputError(live_only[0], True, "-", "no live-replay flag with --offline")
    result = replay_offline(
        args.bag, args.params, out_bag=args.out, csv_path=args.csv, storage=args.storage
    )
    print(summary_text(result))
    return 0


def summary_text(result: ReplayResult) -> str:
    """A few lines on what a replay fed and produced, and how fast."""
    updated = len(result.envelopes) - len(result.release_envelopes)
    speedup = result.span_s / result.wall_s if result.wall_s > 0 else math.inf
    lines = [
        f"fed {result.inputs.get('wind', 0)} wind, {result.inputs.get('release', 0)} release, "
        f"{result.inputs.get('measured_speed', 0)} measured_speed, "
        f"{result.inputs.get('track_occupancy', 0)} track_occupancy messages "
        f"({result.span_s:.0f} s recorded) in {result.wall_s:.2f} s ({speedup:.0f}x real time)",
        f"{len(result.release_envelopes)} envelopes at release, {updated} updated from "
        "measurements",
    ]
    if result.rejected:
        lines.append(
            "rejected: " + ", ".join(f"{k} {v}" for k, v in sorted(result.rejected.items()))
        )
    if result.security is None:
        lines.append("not verified: the parameters name no security.trusted_keys_file")
    else:
        lines.append(
            "verified: " + ", ".join(f"{k} {v}" for k, v in sorted(result.security.items()))
        )
    for path in (result.out_bag, result.csv):
        if path is not None:
            lines.append(f"wrote {path}")
    return "\n".join(lines)
