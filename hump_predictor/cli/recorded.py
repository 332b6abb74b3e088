"""``hump-predictor`` commands on recorded days: calibrate, synth (write days) and replay."""

from __future__ import annotations

import argparse
import csv
import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hump_predictor.bags.records import STORAGES
from hump_predictor.checks import InputError
from hump_predictor.cli import live
from hump_predictor.params.config import (
    PredictorConfig,
    load_yard,
    parameters_from_file,
    with_calibration_file,
)
from hump_predictor.params.declarations import defaults
from hump_predictor.synthetic.days import DEFAULT_START_S
from hump_predictor.synthetic.generator import SEASONS

if TYPE_CHECKING:
    from hump_predictor.calibration.coasting import RunSummary


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from hump_predictor.calibration import fleet

    config = (
        PredictorConfig.from_parameters(with_calibration_file(parameters_from_file(args.params)))
        if args.params
        else PredictorConfig.from_parameters(defaults())
    )
    # Each bag's runs and their identification: one task per bag (calibration.fleet).
    task = functools.partial(fleet.summarise_bag, config=config, season=args.season)
    with fleet.cluster(args.scheduler, args.workers) as client:
        return _calibrate(args, config, fleet.map_bags(task, list(args.bags), client), client)


def _calibrate(
    args: argparse.Namespace,
    config: PredictorConfig,
    per_bag: list[list[RunSummary]],
    client: Any,
) -> int:
    from hump_predictor.calibration import coasting, fleet
    from hump_predictor.calibration.scorecard import scorecard, scorecard_figure, scorecard_lines
    from hump_predictor.calibration.scored import COLUMNS
    from hump_predictor.paper.figures import PLOTTED_COLUMNS, calibration_figures
    from hump_predictor.params.season import load_season_file, write_season_file

    # Only the runs' summaries stay in this process; each later task reads its bag again.
    lost = {id(s) for bag in per_bag for s in coasting.unrouted(bag, config)}
    if lost:
        first = next(s for bag in per_bag for s in bag if id(s) in lost)
        print(
            f"WARNING: {len(lost)} runs left out: their destination track is not a track of the "
            f"yard {config.yard.name} {list(config.yard.tracks)} (e.g. "
            f"{first.track!r} of {first.key})"
        )
        per_bag = [[s for s in bag if id(s) not in lost] for bag in per_bag]
    runs = [s for bag in per_bag for s in bag]
    split = coasting.split_runs(runs, args.split, args.calibration_fraction, args.seed)
    calib_keys, valid_keys = set(split.calibration_ids), set(split.validation_ids)
    # each bag's blind runs, scored bag by bag (one task each): no bag's events outlive it
    blind = [[s.index for s in bag if s.key in valid_keys] for bag in per_bag]
    calib = fleet.detail_bags(
        args.bags,
        [[s for s in bag if s.key in calib_keys] for bag in per_bag],
        config,
        client,
        args.season,
    )
    fits, _ = coasting.class_fits(calib, config)
    if not fits:
        raise InputError(
            "bags",
            args.bags,
            "-",
            f"at least {coasting.MIN_RUNS_PER_CLASS} "
            "measured runs of a known loading state in one season",
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    calibrations = coasting.calibrations_from(fits, config, args.calibration_id)
    provenance = {
        "bags": [str(b) for b in args.bags],
        "split": {
            "by": split.by,
            "seed": split.seed,
            "calibration_fraction": split.calibration_fraction,
            "calibration_runs": list(split.calibration_ids),
            "validation_runs": list(split.validation_ids),
        },
        "fits": [vars(f) for f in fits],
    }
    for season, cal in calibrations.items():
        write_season_file(cal, out / f"season_{season}.yaml", provenance)
    scored = fleet.score_bags(args.bags, blind, config, calibrations, client, args.season)
    with open(out / "validation.csv", "w", newline="") as handle:
        if len(scored):
            writer = csv.DictWriter(handle, fieldnames=list(COLUMNS))
            writer.writeheader()
            writer.writerows(scored.iter_rows())
    calibration_figures({key: scored.column(key) for key in PLOTTED_COLUMNS}, out)
    print(
        f"{len(runs)} runs: {len(split.calibration_ids)} calibrate, "
        f"{len(split.validation_ids)} kept blind "
        f"(split by {split.by}, seed {split.seed}; recorded in the season files)"
    )
    print(" class f_eq: mean +/- its SE, true spread +/- its SE (identification noise removed)")
    for fit in fits:
        print(
            f"  {fit.season:8} {fit.loading:7} f_eq {fit.mean_permille:.3f} +/- "
            f"{fit.mean_se_permille:.3f}, spread {fit.std_permille:.3f} +/- "
            f"{fit.std_se_permille:.3f} permille from {fit.runs} runs (raw spread "
            f"{fit.raw_std_permille:.3f}, noise RMS {fit.noise_rms_permille:.3f}; predicted "
            f"with {fit.predictive_std_permille:.3f})"
        )
    print("Blind validation (measured - predicted P50):")
    for title, keys in (
        ("season and loading state", ("season", "loading")),
        ("route group (the tracks behind a group retarder)", ("route_group",)),
        ("loading state and wind class", ("loading", "wind_class")),
    ):
        print(f" by {title}:")
        for group, m in scored.metrics(*keys).items():
            print(
                f"  {' '.join(f'{g:9}' for g in group)} n={m.count:4d} bias {m.bias_mps:+.3f} "
                f"MAE {m.mae_mps:.3f} RMSE {m.rmse_mps:.3f} m/s, P5-P95 coverage {m.coverage:.0%}"
            )
    card = scorecard(scored)
    print("Blind calibration of the P5-P95 band and of the whole ensemble:")
    print("\n".join(scorecard_lines(card)))
    scorecard_figure(card, out)
    surveys = coasting.surveys_of(calib, config)
    print(
        "Survey check per route (f_eq the speeds imply beyond the route's last switch minus "
        "before it; 0 when the surveyed switch and curve resistance is right):"
    )
    for survey in surveys:
        print(
            f"  track {survey.track:4} beyond {survey.split} ({survey.split_m:g} m): "
            f"{survey.offset_permille:+.2f} +/- {survey.offset_se_permille:.2f} permille "
            f"from {survey.runs} runs{' <- WARNING' if survey.significant else ''}"
        )
    for warning in coasting.survey_warnings(surveys):
        print(f"WARNING: {warning}")
    if args.champion:
        champion = {cal.season: cal for cal in map(load_season_file, args.champion)}
        for season in sorted(calibrations.keys() - champion.keys()):
            print(
                f"champion: no {season} file given; the parameters' {season} prior is the "
                "champion there"
            )
        against = fleet.score_bags(args.bags, blind, config, champion, client, args.season)
        verdict = coasting.compare(against, scored)
        for side in ("champion", "challenger"):
            print(
                f"  {side:10} CRPS {getattr(verdict, f'{side}_crps_mps'):.4f} "
                f"bias {getattr(verdict, f'{side}_bias_mps'):+.4f} "
                f"MAE {getattr(verdict, f'{side}_mae_mps'):.4f} "
                f"RMSE {getattr(verdict, f'{side}_rmse_mps'):.4f} m/s, "
                f"coverage {getattr(verdict, f'{side}_coverage'):.1%}"
            )
        print(f"champion/challenger: {'SWAP' if verdict.swap else 'KEEP'} - {verdict.reason}")
    print(f"wrote {out}/season_*.yaml, validation.csv and validation_*.png")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from hump_predictor.bags.replay import build_parser as replay_parser
    from hump_predictor.bags.replay import run_offline

    options = replay_parser().parse_args(args.rest)
    fleet_flags = options.bags or options.workers is not None or options.scheduler is not None
    if options.offline and fleet_flags:
        return _replay_fleet(options)
    if fleet_flags:
        raise InputError(
            "--offline", False, "-", "--offline with several bags, --workers or --scheduler"
        )
    if options.offline:
        return run_offline(options)  # pure: no ROS loaded
    return live.replay(options)


def _replay_fleet(options: argparse.Namespace) -> int:
    """``replay --offline`` of one or more bags, each as its own Dask task."""
    from hump_predictor.bags.replay import summary_text
    from hump_predictor.calibration import fleet

    if options.out is not None:
        raise InputError("--out", options.out, "-", "no --out with several bags or a cluster")
    if options.csv is not None and not Path(options.csv).is_dir():
        raise InputError("--csv", options.csv, "-", "an existing directory (one CSV per bag)")
    bags = [options.bag, *options.bags]
    with fleet.cluster(options.scheduler, options.workers) as client:
        results = fleet.replay_bags(bags, options.params, client, options.csv)
    for bag, result in zip(bags, results, strict=True):
        print(f"{bag}:\n{summary_text(result)}")
    return 0


def _cmd_synth(args: argparse.Namespace) -> int:
    from hump_predictor.synthetic.days import synth_bag

    config = _yard_config(args.yard) if args.yard else None
    try:
        result = synth_bag(
            args.out,
            days=args.days,
            seasons=args.seasons,
            seed=args.seed,
            duration_s=args.duration_s,
            start_s=args.start_s,
            release_interval_s=args.release_interval_s,
            storage=args.storage,
            config=config,
            track_bearing_deg=args.track_bearing_deg,
        )
    except InputError as err:
        if err.field not in vars(args):
            raise
        flag = "--" + err.field.replace("_", "-")  # name the flag the user typed
        raise InputError(flag, err.value, err.unit, err.expected) from None
    print(
        f"wrote {result.bag} ({result.days} day(s): {result.releases} releases, "
        f"{result.measurements} measurements, {result.occupancy} occupancy reports, "
        f"{result.wind} wind samples) and {result.truth}"
    )
    return 0


def _yard_config(path: str) -> PredictorConfig:
    """The default parameters on the yard file ``path``; errors name ``--yard``."""
    try:
        yard = load_yard(path)
    except InputError as err:  # "yard.file ..." names the flag the user typed
        field = err.field.replace("yard.file", "--yard", 1)
        raise InputError(field, err.value, err.unit, err.expected) from None
    return PredictorConfig.from_parameters(defaults(), yard)


def add_calibrate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``calibrate``."""
    p = sub.add_parser(
        "calibrate",
        help="fit seasonal resistance priors from recorded bags, "
        "and validate them on runs kept blind",
    )
    p.add_argument(
        "bags", nargs="+", help="rosbag2 directories with release, measured_speed and wind"
    )
    p.add_argument(
        "--split",
        choices=["day", "run"],
        default="day",
        help="keep whole days blind, or single runs (default day)",
    )
    p.add_argument(
        "--calibration-fraction",
        type=float,
        default=0.5,
        help="share of days (or runs) used to calibrate (default 0.5)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the split (default 0)")
    p.add_argument("--season", help="season of every run; by default from the release date")
    p.add_argument(
        "--params", help="node parameter file (yard.file, retarder exit speeds, priors, ...)"
    )
    p.add_argument("--calibration-id", default="calibrated", help="prefix of the new ids")
    p.add_argument(
        "--champion",
        nargs="*",
        default=[],
        help="season files in force, compared with the new ones on the blind runs",
    )
    p.add_argument("--out", required=True, help="output directory")
    add_cluster_options(p)
    p.set_defaults(func=_cmd_calibrate)


def add_cluster_options(p: argparse.ArgumentParser) -> None:
    """``--scheduler`` and ``--workers``: run the per-bag work as Dask tasks."""
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run each bag's work as a task on this Dask scheduler (e.g. tcp://10.0.0.5:8786)",
    )
    group.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="run each bag's work as a task on a local Dask cluster of N worker processes",
    )


def add_synth(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``synth``."""
    p = sub.add_parser(
        "synth",
        help="write synthetic recorded yard days to a rosbag2 bag, "
        "with a truth sidecar <OUT>.truth.jsonl",
    )
    p.add_argument("out", help="bag directory to create (must not exist)")
    p.add_argument("--days", type=int, default=1, help="recorded days (default 1)")
    p.add_argument(
        "--seasons",
        nargs="+",
        choices=SEASONS,
        default=["summer"],
        help="seasons of the days, cycled (default summer)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--duration-s",
        type=float,
        default=3600.0,
        help="span of the releases per day [s] (default 3600)",
    )
    p.add_argument(
        "--start-s",
        type=float,
        default=DEFAULT_START_S,
        help="start of the first day [s since epoch] (default 2026-01-05 06:00 UTC)",
    )
    p.add_argument(
        "--release-interval-s",
        type=float,
        default=20.0,
        help="mean time between releases [s] (default 20)",
    )
    p.add_argument(
        "--storage", choices=STORAGES, default="mcap", help="rosbag2 storage (default mcap)"
    )
    p.add_argument(
        "--track-bearing-deg",
        type=float,
        default=180.0,
        help="direction of motion, clockwise from north [deg] (default 180)",
    )
    p.add_argument(
        "--yard",
        help="yard file (the README's yard file section) whose tracks the cuts go to; the "
        "embedded default yard otherwise",
    )
    p.set_defaults(func=_cmd_synth)


def add_replay(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register ``replay``; it parses its own flags
    (:func:`hump_predictor.bags.replay.build_parser`)."""
    p = sub.add_parser(
        "replay",
        help="replay a recorded bag: over DDS, or --offline through the predictor",
        add_help=False,
    )
    p.set_defaults(func=_cmd_replay, forward=True)
