"""Per-bag work of a fleet on Dask: each bag's identification, details, blind scoring or
offline replay is a task.

A railway calibrates and re-scores all its humps together, years of bags at once.  The
work of one bag (read it, group its runs, identify their f_eq; the noise terms and survey
offsets of its calibration runs; score its blind runs against a calibration; or replay it
through the predictor) depends on nothing but the bag and the parameters, so it runs as one
``dask.distributed`` task per bag, on an existing cluster (``--scheduler ADDRESS``) or a
:class:`distributed.LocalCluster` of this machine (``--workers N``).  Without either, the
same function runs bag by bag in this process; the results are the same (the order of the
bags is kept, and each bag's work never depends on where it runs).

``calibrate`` keeps only each run's :class:`~hump_predictor.calibration.coasting.RunSummary`
(a few numbers) between the tasks, and each task reads its bag again: a year of one hump
(730,000 runs) then needs a few hundred bytes per run in the main process, not the runs
with their readings.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from hump_predictor.bags.reader import read_bag
from hump_predictor.bags.replay import ReplayResult, replay_offline
from hump_predictor.calibration.coasting import (
    CoastingRun,
    Event,
    RunSummary,
    Scored,
    runs_from_events,
    summarise,
    validate,
    with_details,
)
from hump_predictor.checks import InputError
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.season import SeasonCalibration
from hump_predictor.service.events import Measurement, Occupancy, Release, WindSample

T = TypeVar("T")
R = TypeVar("R")


@contextlib.contextmanager
def cluster(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A ``distributed.Client``: of the scheduler at ``scheduler`` (``tcp://host:8786``), or
    of a new LocalCluster of ``workers`` processes (one thread each, as the numpy work
    holds the GIL between its array passes); None (this process) without either."""
    if scheduler is not None and workers is not None:
        raise InputError("--workers", workers, "-", "either --scheduler or --workers, not both")
    if scheduler is None and workers is None:
        yield None
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    if workers is None or workers < 1:
        raise InputError("--workers", workers, "-", "a number of workers >= 1")
    with (
        LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=":0") as local,
        Client(local) as client,
    ):
        yield client


def map_bags(func: Callable[[T], R], items: Sequence[T], client: Any) -> list[R]:
    """``[func(item) for item in items]``, one Dask task per item on ``client`` (in order)."""
    if client is None:
        return [func(item) for item in items]
    futures = client.map(func, items, pure=False)
    return list(client.gather(futures))


def bag_events(path: str | Path) -> list[Event]:
    """The calibration inputs of one bag (wind, releases, measurements, occupancy), in the
    core's types; the envelopes a bag may hold are left out."""
    return [
        value
        for _, _, value in read_bag(path, required=("release", "measured_speed"))
        if isinstance(value, WindSample | Release | Measurement | Occupancy)
    ]


def bag_runs(
    path: str | Path, config: PredictorConfig, season: str | None = None
) -> list[CoastingRun]:
    """One bag's coasting runs (:func:`coasting.runs_from_events`), in the same order each
    time it is read: a :class:`~hump_predictor.calibration.coasting.RunSummary`'s ``index``
    finds its run again."""
    return runs_from_events(bag_events(path), config, season=season)


def summarise_bag(
    path: str | Path, config: PredictorConfig, season: str | None = None
) -> list[RunSummary]:
    """One bag's first task of ``calibrate``: its runs' summaries with their f_eq [permille]
    and RMS residual [m/s] (:func:`coasting.summarise`; NaN for a run of unknown loading,
    which the calibration does not use).  Only the summaries leave the task."""
    return summarise(bag_runs(path, config, season), config)


def detail_bags(
    bags: Sequence[str | Path],
    kept: Sequence[Sequence[RunSummary]],
    config: PredictorConfig,
    client: Any,
    season: str | None = None,
) -> list[RunSummary]:
    """``calibrate``'s second task per bag: the summaries ``kept`` of each bag's calibration
    runs (in the order of ``bags``) with their noise terms and survey offsets
    (:func:`coasting.with_details`), the bag read again for their readings."""
    jobs = [(str(bag), list(k)) for bag, k in zip(bags, kept, strict=True) if k]
    task = functools.partial(_detail_job, config=config, season=season)
    return [summary for done in map_bags(task, jobs, client) for summary in done]


def _detail_job(
    job: tuple[str, list[RunSummary]], config: PredictorConfig, season: str | None
) -> list[RunSummary]:
    bag, kept = job
    runs = bag_runs(bag, config, season)
    return with_details([runs[s.index] for s in kept], kept, config)


def score_bags(
    bags: Sequence[str | Path],
    kept: Sequence[Sequence[int]],
    config: PredictorConfig,
    calibrations: Mapping[str, SeasonCalibration],
    client: Any,
    season: str | None = None,
) -> Scored:
    """The blind scores of each bag's validation runs (``kept``: their indices among the
    bag's runs, :func:`bag_runs`, in the order of ``bags``) against ``calibrations``: one
    task per bag, whose events are replayed through fresh predictors as the node saw that
    bag (:func:`coasting.validate`); the rows in bag order.  Only one bag's events are read
    at a time, in each worker, and only the scored rows leave it."""
    jobs = [(str(bag), list(k)) for bag, k in zip(bags, kept, strict=True) if k]
    task = functools.partial(
        _score_job, config=config, calibrations=dict(calibrations), season=season
    )
    out = Scored()
    for scored in map_bags(task, jobs, client):
        out.extend(scored)
    return out


def _score_job(
    job: tuple[str, list[int]],
    config: PredictorConfig,
    calibrations: dict[str, SeasonCalibration],
    season: str | None,
) -> Scored:
    bag, kept = job
    events = bag_events(bag)
    runs = runs_from_events(events, config, season=season)
    return validate([runs[i] for i in kept], config, calibrations, events)


def replay_bags(
    bags: Sequence[str | Path],
    params: str | Path | Mapping[str, object] | None,
    client: Any,
    csv_dir: str | Path | None = None,
) -> list[ReplayResult]:
    """``replay --offline`` of each bag as its own task, with a fresh predictor each (a bag
    is a recording of one node); ``csv_dir``: one CSV per bag, ``<bag name>.csv``."""
    names = [Path(b).name for b in bags]
    if csv_dir is not None and len(set(names)) < len(names):
        raise InputError("--csv", str(csv_dir), "-", "bags of distinct names (one CSV each)")
    jobs = [
        (str(bag), params, None if csv_dir is None else str(Path(csv_dir) / f"{name}.csv"))
        for bag, name in zip(bags, names, strict=True)
    ]
    return map_bags(_replay_job, jobs, client)


def _replay_job(
    job: tuple[str, str | Path | Mapping[str, object] | None, str | None],
) -> ReplayResult:
    bag, params, csv_path = job
    return replay_offline(bag, params, csv_path=csv_path)
