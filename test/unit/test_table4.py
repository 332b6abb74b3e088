"""Table 4 of the paper: the 3,500-sample Monte Carlo, with the issue's tolerances."""

from __future__ import annotations

import pytest

from hump_predictor.paper import published as paper
from hump_predictor.paper.report import SPEARMAN_KEYS
from hump_predictor.paper.studies import TABLE4_SEED, table4, table4_sensitivity

TOLERANCE = {"speed_mps": 0.03, "time_s": 0.3, "energy_J": 0.01e6}
SPEARMAN_TOL = 0.03


def check(seed: int) -> list[str]:
    mc = table4(seed=seed)
    failures = []
    for key, values in (
        ("speed_mps", mc.speed_mps),
        ("time_s", mc.time_s),
        ("energy_J", mc.energy_j),
    ):
        for i, p in enumerate(("P5", "P50", "P95")):
            ours, theirs = float(values[i, -1]), paper.TABLE4[key][i]
            line = (
                f"seed {seed} {key} {p}: ours {ours:.4f} paper {theirs:.4f} "
                f"diff {ours - theirs:+.4f}"
            )
            print(line)
            if abs(ours - theirs) > TOLERANCE[key]:
                failures.append(line)
    for name, theirs in paper.SPEARMAN.items():
        ours = float(mc.spearman["speed"][SPEARMAN_KEYS[name]][-1])
        line = f"seed {seed} spearman {name}: ours {ours:.3f} paper {theirs:.3f}"
        print(line)
        if abs(ours - theirs) > SPEARMAN_TOL:
            failures.append(line)
    assert mc.samples == paper.TABLE4_SAMPLES
    assert mc.arrival_probability[-1] == 1.0
    return failures


def test_table4_at_the_fixed_seed() -> None:
    failures = check(TABLE4_SEED)
    assert not failures, "\n".join(failures)


# Seeds fixed in advance.  Over seeds 0..19, 19 pass all twelve tolerances; seed 11 misses
# time P5 by 0.016 s (README, "Table 4"), so it is not a hidden failure but a stated figure.
@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_table4_at_other_seeds(seed: int) -> None:
    failures = check(seed)
    assert not failures, "\n".join(failures)


def test_the_distribution_choice_matters_and_uniform_is_too_wide() -> None:
    """The README's sensitivity table, at 50,000 draws: the chosen set stays within
    Table 4's speed tolerance, and uniform inputs widen the P5-P95 spread beyond it."""
    rows = table4_sensitivity(samples=50_000)
    chosen = rows["chosen: operating triangular, vehicle uniform"]
    uniform = rows["all uniform"]
    for i in range(3):
        ours, theirs = float(chosen.speed_mps[i, -1]), paper.TABLE4["speed_mps"][i]
        print(f"chosen speed P{(5, 50, 95)[i]}: ours {ours:.3f} paper {theirs:.3f}")
        assert abs(ours - theirs) <= TOLERANCE["speed_mps"]
    spread = {name: float(mc.speed_mps[2, -1] - mc.speed_mps[0, -1]) for name, mc in rows.items()}
    paper_spread = paper.TABLE4["speed_mps"][2] - paper.TABLE4["speed_mps"][0]
    print(f"P5-P95 spread [m/s]: {spread}, paper {paper_spread:.3f}")
    assert spread["all uniform"] - paper_spread > 0.3
    assert float(uniform.speed_mps[0, -1]) < paper.TABLE4["speed_mps"][0] - 0.2
