"""A cut predicted to stall still gets an envelope, flagged STALL_RISK (issue 11's guard bug).

Time percentiles are taken over the whole ensemble: a sample that stops short never passes the
later chainages, so the time percentile p is NaN where fewer than p % of the samples arrive,
and the published times increase along the route wherever they are finite.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hump_predictor.params.config import PredictorConfig
from hump_predictor.params.declarations import defaults
from hump_predictor.physics.inputs import Loading
from hump_predictor.service.envelope import Envelope, Status, guard
from hump_predictor.service.events import Release, WindSample
from hump_predictor.service.predictor import Predictor, ReleaseOutcome
from hump_predictor.uncertainty.ensemble import percentiles

T0 = 1_800_000_000.0


def _envelope_for(
    loaded_mean_permille: float,
    samples: int = 2000,
    wind_mps: float | None = 2.0,
    speed_mps: float = 0.8,
    loading: Loading = Loading.LOADED,
) -> ReleaseOutcome:
    values = {
        **defaults(),
        "ensemble.samples": samples,
        "calibration.summer.loaded_resistance_mean_permille": loaded_mean_permille,
    }
    predictor = Predictor(PredictorConfig.from_parameters(values), T0)
    for i in range(30 if wind_mps is not None else 0):
        predictor.on_wind(WindSample(T0 + 70 + i, "a", wind_mps, 0.0, np.nan), T0 + 70 + i)
    release = Release(
        stamp_s=T0 + 100,
        cut_id="C1",
        sequence=1,
        speed_mps=speed_mps,
        mass_kg=68_000.0,
        wagon_count=1,
        loading=loading,
        destination_track="3",
    )
    return predictor.on_release(release, T0 + 100)


@pytest.mark.parametrize(
    ("samples", "wind_mps", "speed_mps", "loading"),
    [
        (10_000, None, 0.8, Loading.LOADED),  # no wind: the wide fallback
        (10_000, None, 1.5, Loading.LOADED),
        (2000, 2.0, 3.0, Loading.UNKNOWN),  # half the mixture stalls
    ],
)
def test_the_stall_case_of_the_state_machine_gets_a_flagged_envelope(
    samples: int, wind_mps: float | None, speed_mps: float, loading: Loading
) -> None:
    # 19.5 permille is inside the declared range [0, 30]; before the fix the guard refused
    # these envelopes ("median time not increasing along the chainages").
    outcome = _envelope_for(19.5, samples, wind_mps, speed_mps, loading)
    assert outcome.problems == ()
    env = outcome.envelope
    assert env is not None
    assert env.status & Status.STALL_RISK
    assert env.arrival_probability[-1] < 0.5
    assert guard(env) == []
    assert np.isnan(env.time_s[2, -1])  # P95 time at coupling: most samples never get there


@pytest.mark.parametrize("mean_permille", [1.3, 4.0, 6.0, 9.0, 19.5])
def test_times_follow_the_arrival_rule(mean_permille: float) -> None:
    env = _envelope_for(mean_permille).envelope
    assert env is not None
    arrive = env.arrival_probability
    for row, share in zip(env.time_s, (0.05, 0.50, 0.95), strict=True):
        finite = np.isfinite(row)
        # reached by this share of the ensemble exactly where that many samples arrive
        # (one sample of slack for the interpolation between order statistics)
        assert np.all(finite[arrive >= share + 1 / env.samples])
        assert not np.any(finite[arrive < share])
        assert np.all(np.diff(row[finite]) > 0)


def test_percentiles_treat_inf_as_beyond_every_number() -> None:
    column = np.array([[1.0], [2.0], [3.0], [np.inf]])
    # linear interpolation: positions 0, 1.5, 2.25 and 3 of the sorted column
    got = percentiles(column, (0.0, 50.0, 75.0, 100.0))[:, 0]
    assert got[:2] == pytest.approx([1.0, 2.5])
    assert np.isposinf(got[2]) and np.isposinf(got[3])
    assert percentiles(np.array([[1.0], [np.inf]]), (0.0,))[0, 0] == 1.0
    assert np.isnan(percentiles(np.array([[np.nan], [np.nan]]), (50.0,))[0, 0])


def test_guard_refuses_times_that_contradict_the_rule() -> None:
    env = _envelope_for(1.3).envelope
    assert env is not None and guard(env) == []
    falling = env.time_s.copy()
    falling[:, -1] = falling[:, -2] - 1.0  # still P5 <= P50 <= P95
    assert any("increasing" in p for p in guard(_with_times(env, falling)))
    holes = env.time_s.copy()
    holes[1, 3] = np.nan  # missed by half the cuts, then reached again
    assert guard(_with_times(env, holes))


def _with_times(env: Envelope, times: np.ndarray) -> Envelope:
    return replace(env, time_s=times)
