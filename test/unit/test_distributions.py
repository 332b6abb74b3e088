"""Input distributions: moments, bounds, seeding and YAML parsing."""

from __future__ import annotations

import numpy as np
import pytest

from hump_predictor.checks import InputError
from hump_predictor.uncertainty.distributions import (
    Empirical,
    Fixed,
    Gamma,
    LogNormal,
    Mixture,
    Normal,
    Triangular,
    TruncatedNormal,
    Uniform,
    check_support,
    from_mapping,
)
from hump_predictor.uncertainty.priors import DESIGN_RULES_1520, design_rule_category

N = 400_000
CASES = [
    Fixed(2.5),
    Uniform(1.8, 4.2),
    Triangular(1.8, 2.5, 4.2),
    Normal(0.0, 3.0),
    TruncatedNormal(2.5, 1.0, 1.8, 4.2),
    LogNormal(2.0, 0.5),
    Gamma(1.54, 0.59),
    Empirical((1.0, 2.0, 2.0, 5.0)),
    Mixture((Gamma(1.4, 0.5), Gamma(1.75, 0.67)), (0.3, 0.7)),
]


@pytest.mark.parametrize("dist", CASES, ids=lambda d: type(d).__name__)
def test_moments_and_bounds(dist) -> None:
    x = dist.sample(np.random.default_rng(11), N)
    assert x.shape == (N,)
    se = dist.std / np.sqrt(N)
    assert abs(x.mean() - dist.mean) <= 5 * se + 1e-12
    assert x.std() == pytest.approx(dist.std, rel=0.01, abs=1e-12)
    low, high = dist.support()
    assert x.min() >= low and x.max() <= high


def test_seeded_draws_repeat() -> None:
    for dist in CASES:
        a = dist.sample(np.random.default_rng(5), 50)
        b = dist.sample(np.random.default_rng(5), 50)
        np.testing.assert_array_equal(a, b)


def test_gamma_parameters_from_mean_and_std() -> None:
    g = Gamma(1.54, 0.59)
    assert g.shape == pytest.approx((1.54 / 0.59) ** 2)
    assert g.shape * g.scale == pytest.approx(1.54)


def test_unbounded_family_refused_where_it_can_leave_the_physical_range() -> None:
    with pytest.raises(InputError, match=r"resistance_permille .* reaches"):
        check_support("resistance_permille", Normal(2.5, 1.0), "permille", 0.0, 30.0)
    check_support("resistance_permille", Gamma(2.5, 1.0), "permille", 0.0, 30.0)


def test_from_mapping_every_kind() -> None:
    assert from_mapping("x", 3.0) == Fixed(3.0)
    assert from_mapping("x", {"kind": "triangular", "low": 1, "mode": 2, "high": 3}) == Triangular(
        1, 2, 3
    )
    assert from_mapping("x", {"kind": "gamma", "mean": 1.5, "std": 0.5}) == Gamma(1.5, 0.5)
    assert from_mapping(
        "x", {"kind": "truncated_normal", "mean": 0, "std": 1, "low": -1, "high": 1}
    ) == TruncatedNormal(0, 1, -1, 1)
    assert from_mapping("x", {"kind": "empirical", "values": [1, 2]}) == Empirical((1.0, 2.0))
    mixed = from_mapping(
        "x",
        {
            "kind": "mixture",
            "weights": [0.5, 0.5],
            "components": [1.0, {"kind": "uniform", "low": 0, "high": 1}],
        },
    )
    assert mixed == Mixture((Fixed(1.0), Uniform(0.0, 1.0)), (0.5, 0.5))


@pytest.mark.parametrize(
    ("data", "fragment"),
    [
        ({"kind": "weibull"}, "x.kind = 'weibull'"),
        ({"kind": "uniform", "low": 1}, "uniform takes exactly the keys"),
        ({"kind": "uniform", "low": 2, "high": 1}, "uniform.high = 1"),
        ({"kind": "triangular", "low": 1, "mode": 5, "high": 3}, "triangular.mode = 5"),
        ({"kind": "gamma", "mean": -1, "std": 1}, "gamma.mean = -1"),
        ({"kind": "normal", "mean": float("nan"), "std": 1}, "x.mean = nan"),
        ({"kind": "mixture", "components": [1.0, 2.0], "weights": [0.5, 0.6]}, "sum(mixture"),
        ("fast", "a number or a mapping"),
    ],
)
def test_bad_distributions_are_named(data, fragment: str) -> None:
    with pytest.raises(InputError) as info:
        from_mapping("x", data)
    assert fragment in str(info.value)


def test_design_rule_priors() -> None:
    means = [c.mean_permille for c in DESIGN_RULES_1520]
    assert means == sorted(means, reverse=True)  # heavier wagons roll better
    assert design_rule_category(20_000).label == "< 28 t"
    assert design_rule_category(28_000).label == "28-44 t"
    assert design_rule_category(59_999).label == "44-60 t"
    assert design_rule_category(90_000).label == "60-72 t"
    prior = design_rule_category(50_000).distribution
    assert (prior.mean, prior.std) == (1.40, 0.50)


def test_gamma_support_is_scipys_tail_quantile() -> None:
    from scipy import stats

    from hump_predictor.uncertainty.distributions import TAIL

    for mean, std in ((2.5, 1.0), (0.3, 2.0), (40.0, 0.5), (1.0, 1.0)):
        dist = Gamma(mean, std)
        expected = float(stats.gamma(dist.shape, scale=dist.scale).ppf(1 - TAIL))
        assert dist.support() == (0.0, expected)
