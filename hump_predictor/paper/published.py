"""Published values of the seed paper, for side-by-side comparison.

Djabbarov et al., "Numerical analysis of freight wagon rolling dynamics on a
classification hump": Table 1 (baseline), Section 2.5 (verification), Table 2,
Table 3 and Section 3.3 (factorial), Table 4 and Section 3.4 (Monte Carlo).
"""

from __future__ import annotations

# Section 2.5 / Eq. 5: zero-drag verification of the time-stepping.
VERIFICATION = {"analytic_mps": 4.178968, "numeric_mps": 4.179444, "relative_difference": 0.00011}

# Table 2: (loading, mass [kg], wind [m/s]) -> ideal, constant, relative-wind speeds [m/s].
TABLE2 = {
    ("loaded", 68_000.0, -12.0): (4.630, 4.179, 3.869),
    ("loaded", 68_000.0, 0.0): (4.630, 4.179, 4.167),
    ("loaded", 68_000.0, 12.0): (4.630, 4.179, 4.295),
    ("empty", 24_000.0, -12.0): (4.630, 4.179, 3.277),
    ("empty", 24_000.0, 0.0): (4.630, 4.179, 4.145),
    ("empty", 24_000.0, 12.0): (4.630, 4.179, 4.488),
}
# Table 2 deviations [%]: ideal and constant relative to the relative-wind speed.
TABLE2_DEVIATION_PCT = {
    ("loaded", -12.0): (19.7, 8.0),
    ("loaded", 0.0): (11.1, 0.3),
    ("loaded", 12.0): (7.8, -2.7),
    ("empty", -12.0): (41.3, 27.5),
    ("empty", 0.0): (11.7, 0.8),
    ("empty", 12.0): (3.2, -6.9),
}
# Section 3.2: loaded wagon, headwind and tailwind: travel time [s], energy [J].
LOADED_TIME_S = {-12.0: 27.21, 12.0: 24.89}
LOADED_ENERGY_J = {-12.0: 0.509e6, 12.0: 0.627e6}

# Table 3 factor levels (low, high), in the units named.
FACTORIAL_LEVELS = {
    "grade": (16.0, 20.0),  # gradient [permille]
    "resistance": (2.0, 4.0),  # f_eq [permille]
    "wind": (-12.0, 12.0),  # [m/s], positive = tailwind
    "mass": (24_000.0, 68_000.0),  # [kg]
}
# Table 3: effects on end speed [m/s]; the paper gives these seven.
FACTORIAL = {
    "wind": 0.837,
    "grade": 0.552,
    "wind:mass": -0.403,
    "resistance": -0.277,
    "mass": 0.203,
    "grade:wind": -0.052,
    "resistance:wind": 0.026,
}

# Table 4: 3,500-sample Monte Carlo percentiles (P5, P50, P95).
TABLE4 = {
    "speed_mps": (3.659, 4.074, 4.403),
    "time_s": (24.14, 26.14, 28.89),
    "energy_J": (0.205e6, 0.376e6, 0.571e6),
}
TABLE4_SAMPLES = 3500
# Section 3.4: Spearman rank correlations with end speed.
SPEARMAN = {"gradient": 0.738, "wind": 0.503, "resistance": -0.275}
