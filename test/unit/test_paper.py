"""The seed paper's published values, with the tolerances the issue sets.

Each test prints ours, the paper's and the difference side by side (``pytest -s``).
"""

from __future__ import annotations

import pytest

from hump_predictor.paper import published as paper
from hump_predictor.paper.studies import factorial_study, table2, verification
from hump_predictor.physics.simulation import Method

SPEED_TOL_MPS = 0.002
FACTORIAL_TOL_MPS = 0.003


def side_by_side(name: str, ours: float, theirs: float) -> str:
    line = f"{name:40} ours {ours:10.6f}  paper {theirs:10.6f}  diff {ours - theirs:+.6f}"
    print(line)
    return line


def test_verification_eq5_within_002_percent() -> None:
    check = verification()
    side_by_side("Eq. 5 analytic [m/s]", check.analytic_mps, paper.VERIFICATION["analytic_mps"])
    side_by_side("paper method, interpolated [m/s]", check.numeric_mps, check.analytic_mps)
    msg = side_by_side(
        "paper method, first state past L [m/s]",
        check.first_past_end_mps,
        paper.VERIFICATION["numeric_mps"],
    )
    assert check.analytic_mps == pytest.approx(paper.VERIFICATION["analytic_mps"], abs=5e-7)
    assert abs(check.relative_difference) < 0.0002
    # the paper's 4.179444 is the uninterpolated first state beyond L of the same scheme
    assert check.first_past_end_mps == pytest.approx(
        paper.VERIFICATION["numeric_mps"], abs=5e-7
    ), msg


@pytest.mark.parametrize("method", [Method.ACCURATE, Method.PAPER])
def test_table2_speeds_within_0002(method: Method) -> None:
    failures = []
    for row in table2(method):
        ref = paper.TABLE2[(row.loading, row.mass_kg, row.wind_mps)]
        for i, key in enumerate(("ideal_mps", "constant_mps", "relative_wind_mps")):
            line = side_by_side(
                f"{method.value} {row.loading} {row.wind_mps:+.0f} {key}",
                getattr(row, key),
                ref[i],
            )
            if abs(getattr(row, key) - ref[i]) > SPEED_TOL_MPS:
                failures.append(line)
    assert not failures, "\n".join(failures)


def test_table2_deviations_time_and_energy() -> None:
    rows = {(r.loading, r.wind_mps): r for r in table2()}
    for (loading, wind), (ideal_pct, constant_pct) in paper.TABLE2_DEVIATION_PCT.items():
        row = rows[(loading, wind)]
        side_by_side(
            f"{loading} {wind:+.0f} ideal deviation [%]", row.ideal_deviation_pct, ideal_pct
        )
        assert row.ideal_deviation_pct == pytest.approx(ideal_pct, abs=0.06)
        assert row.constant_deviation_pct == pytest.approx(constant_pct, abs=0.06)
    for wind, time_s in paper.LOADED_TIME_S.items():
        row = rows[("loaded", wind)]
        side_by_side(f"loaded {wind:+.0f} time [s]", row.time_s, time_s)
        side_by_side(
            f"loaded {wind:+.0f} energy [MJ]",
            row.energy_J / 1e6,
            paper.LOADED_ENERGY_J[wind] / 1e6,
        )
        assert row.time_s == pytest.approx(time_s, abs=0.015)
        assert row.energy_J == pytest.approx(paper.LOADED_ENERGY_J[wind], abs=0.0006e6)


def test_table3_factorial_effects() -> None:
    result = factorial_study()
    effects = {**result.main, **result.interaction}
    assert len(result.main) == 4 and len(result.interaction) == 6
    assert result.design.shape == (16, 4)
    failures = []
    for name, value in paper.FACTORIAL.items():
        line = side_by_side(f"factorial {name} [m/s]", effects[name], value)
        if abs(effects[name] - value) > FACTORIAL_TOL_MPS:
            failures.append(line)
    assert not failures, "\n".join(failures)
    # the interactions the paper calls small, small
    for name in ("grade:resistance", "grade:mass", "resistance:mass"):
        assert abs(effects[name]) < 0.03, name
