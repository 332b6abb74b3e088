"""The per-bag work on a Dask LocalCluster of 2 worker processes gives exactly what it gives
bag by bag in this process: each bag's runs and f_eq identifications, its blind scores, and
its offline replay (every envelope, counter and diagnostic)."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from hump_predictor.bags.replay import replay_offline
from hump_predictor.calibration import coasting, fleet
from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.synthetic.days import synth_bag

SAMPLES = 500  # the replay's ensemble size: identical results, not accuracy, are tested


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("fleet")
    out = []
    for i, season in enumerate(("winter", "summer", "autumn")):
        bag = root / f"day_{i}"
        synth_bag(
            bag,
            days=1,
            seasons=[season],
            seed=40 + i,
            duration_s=900.0,
            start_s=1_780_000_000.0 + i * 86_400.0,
            release_interval_s=30.0,
        )
        out.append(bag)
    return out


@pytest.fixture(scope="module")
def client():
    with fleet.cluster(None, 2) as c:
        assert len(c.scheduler_info()["workers"]) == 2
        yield c


def test_identification_per_bag_is_identical_on_two_workers(bags, client) -> None:
    """The first task (the runs' summaries with their f_eq) and the second (the calibration
    runs' noise terms and survey offsets, the bag read again): the same on 2 workers, and
    the same as the runs of each bag summarised in this process."""
    config = PredictorConfig.from_parameters(defaults())
    task = functools.partial(fleet.summarise_bag, config=config)
    here = fleet.map_bags(task, bags, None)
    there = fleet.map_bags(task, bags, client)
    assert repr(here) == repr(there)  # repr: NaN fields compare
    assert sum(len(summaries) for summaries in here) > 60
    runs = fleet.bag_runs(bags[0], config)
    assert repr(here[0]) == repr(coasting.summarise(runs, config))
    assert [s.key for s in here[0]] == [r.key for r in runs]
    identified = sum(np.isfinite(s.f_permille) for summaries in here for s in summaries)
    assert identified > 40
    kept = [[s for s in summaries if np.isfinite(s.f_permille)][::2] for summaries in here]
    detailed = fleet.detail_bags(bags, kept, config, None)
    assert repr(detailed) == repr(fleet.detail_bags(bags, kept, config, client))
    chosen = [runs[s.index] for s in kept[0]]
    assert repr(detailed[: len(kept[0])]) == repr(coasting.with_details(chosen, kept[0], config))
    assert sum(s.noise is not None for s in detailed) > 0.9 * len(detailed)
    assert sum(np.isfinite(s.offset_permille) for s in detailed) > len(detailed) / 2


def test_offline_replay_per_bag_is_identical_on_two_workers(bags, client, tmp_path) -> None:
    params = {**defaults(), "ensemble.samples": SAMPLES}
    (tmp_path / "here").mkdir()
    (tmp_path / "there").mkdir()
    here = fleet.replay_bags(bags, params, None, tmp_path / "here")
    there = fleet.replay_bags(bags, params, client, tmp_path / "there")
    alone = replay_offline(bags[1], params)  # the plain single-bag replay
    assert [len(r.envelopes) for r in here] == [len(r.envelopes) for r in there]
    assert len(alone.envelopes) == len(here[1].envelopes) > 10
    for a, b in zip([*here, alone], [*there, here[1]], strict=True):
        assert a.counters == b.counters and a.inputs == b.inputs
        for (t_a, env_a), (t_b, env_b) in zip(a.envelopes, b.envelopes, strict=True):
            assert t_a == t_b and env_a.cut_id == env_b.cut_id
            np.testing.assert_array_equal(env_a.speed_mps, env_b.speed_mps)
            np.testing.assert_array_equal(env_a.time_s, env_b.time_s)
    for bag in bags:
        name = f"{bag.name}.csv"
        assert (tmp_path / "here" / name).read_text() == (tmp_path / "there" / name).read_text()


def test_blind_scoring_per_bag_is_identical_on_two_workers(bags, client) -> None:
    """Each bag's blind runs scored as one task: the same rows on 2 workers as here, and the
    same as :func:`coasting.validate` of that bag alone, in bag order."""
    config = PredictorConfig.from_parameters({**defaults(), "ensemble.samples": SAMPLES})
    per_bag = fleet.map_bags(functools.partial(fleet.summarise_bag, config=config), bags, None)
    # every third known run of each bag kept blind; the middle bag keeps none (no task)
    blind = [
        [] if i == 1 else [s.index for s in summaries if s.loading is not Loading.UNKNOWN][::3]
        for i, summaries in enumerate(per_bag)
    ]
    calibrations = {}  # the parameters' own priors
    here = fleet.score_bags(bags, blind, config, calibrations, None)
    there = fleet.score_bags(bags, blind, config, calibrations, client)
    runs = fleet.bag_runs(bags[2], config)
    alone = coasting.validate(
        [runs[i] for i in blind[2]], config, calibrations, fleet.bag_events(bags[2])
    )
    assert len(here.rows) > 40 and {r["run"] for r in here.rows} == {
        per_bag[b][i].key for b, kept in enumerate(blind) for i in kept
    }
    assert repr(here.rows) == repr(there.rows)  # repr: NaN fields compare
    assert repr(here.rows[-len(alone.rows) :]) == repr(alone.rows)
