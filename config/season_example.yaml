# A season calibration file: what `hump-predictor calibrate` writes, and what the node loads
# when the parameter calibration.file is set to its path (see README, "Seasonal calibration").
#
# season:          the season it calibrates; must be one of calibration.seasons
# calibration_id:  stamped on every envelope predicted with it
# empty / loaded:  the gamma prior of the equivalent resistance f_eq of each loading state,
#                  resistance_mean_permille and resistance_std_permille [permille]
#                  (1.9 means 1.9 permille; a ratio such as 0.0019 is refused)
season: winter
calibration_id: example-winter
empty:
  resistance_mean_permille: 2.6
  resistance_std_permille: 0.8
loaded:
  resistance_mean_permille: 1.8
  resistance_std_permille: 0.5
