# hump_predictor_node parameters: the embedded default yard.
#
# Every key: meaning [unit], accepted range, default, and whether it is read-only.
# Gradients and resistances are in per mille (18 means 18 permille, never 0.018);
# a value below 0.1 permille is refused as a probable ratio. Masses are in kg.
# A value out of range, of the wrong type or in the wrong unit makes the node
# refuse to start, naming the key.
#
# Generated from hump_predictor/params/declarations.py by
# `python -m hump_predictor.params.docs`: edit the table there, not this file.
hump_predictor:
  ros__parameters:

    # The yard: the route tree from the release point to every classification track.
    # Structural (read-only): change the file and restart.
    yard:
      # Path of the yard file: the route tree from the release point to every classification track (see the README's yard file section); empty = the embedded default yard. Validated as a whole at start-up [-]. Default "". Read-only.
      file: ""
    # Direction of motion down the hump, clockwise from true north; projects the wind onto the track [deg]. Range [0, 360]. Default 180.0. Read-only.
    track_bearing_deg: 180.0
    # Configure and activate the lifecycle node at start-up, without a lifecycle manager [-]. Default true. Read-only.
    autostart: true

    # Who may drive the lifecycle node's transitions.
    lifecycle:
      # Accept lifecycle transitions asked for through the node's change_state service (anyone on the DDS domain can call it); false: every external transition is refused and counted (lifecycle_refused in the security diagnostics), and only autostart and SIGINT/SIGTERM drive the node, so it needs autostart: true [-]. Default true. Read-only.
      external_control: true

    # Physical constants.
    physics:
      # Gravitational acceleration g [m/s^2]. Range [9.7, 9.9]. Default 9.81. Read-only.
      gravity_mps2: 9.81
      # Air density rho [kg/m^3]. Range [0.9, 1.5]. Default 1.225.
      air_density_kgpm3: 1.225

    # Cut properties used unless a release overrides them.
    vehicle:
      # Rotating-mass coefficient kappa, m_eff = m (1 + kappa) [-]. Range [0, 0.5]. Default 0.06.
      kappa: 0.06
      # Frontal area A of a cut unless the release overrides it [m^2]. Range [1, 30]. Default 9.5.
      frontal_area_m2: 9.5
      # Drag coefficient C_D of a cut unless the release overrides it [-]. Range [0.1, 5]. Default 1.2.
      drag_coefficient: 1.2

    # The Monte Carlo ensemble run for every release.
    ensemble:
      # Monte Carlo samples per release [-]. Range [100, 200000]. Default 10000.
      samples: 10000
      # Base seed; a release's ensemble is seeded with (seed, sequence) [-]. Range [0, 2147483647]. Default 0.
      seed: 0
      # Largest integration step of the accurate method [m]. Range [0.5, 50]. Default 20.0.
      step_m: 20.0
      # Standard deviation of the release radar [m/s]. Range [0, 1]. Default 0.03.
      release_speed_sigma_mps: 0.03
      # Standard deviation of the weighed mass [%]. Range [0, 20]. Default 1.0.
      mass_sigma_pct: 1.0
      # Standard deviation of the surveyed gradient's error common to all sections that the calibration leaves: 0 when the season's f_eq was identified on this yard's own runs (a common gradient error acts as an f_eq offset, so the class means hold it already); the survey's accuracy when the calibration comes from another yard [permille]. Range [0, 5]. Default 0.0.
      gradient_sigma_permille: 0.0

    # Wind handling: averaging, staleness, and the fallback used when wind is stale or missing.
    wind:
      # Averaging window of the anemometer samples [s]. Range [1, 3600]. Default 60.0.
      window_s: 60.0
      # Age of the newest valid wind sample after which it is stale [s]. Range [1, 3600]. Default 30.0.
      stale_after_s: 30.0
      # A wind sample stamped further than this in the future is rejected [s]. Range [0, 60]. Default 2.0.
      future_tolerance_s: 2.0
      # Smallest standard deviation of the sampled track wind [m/s]. Range [0, 10]. Default 0.5.
      sigma_floor_mps: 0.5
      # Share of the mean gust excess (gust - mean) added as wind spread [-]. Range [0, 2]. Default 0.5.
      gust_factor: 0.5
      # Anemometer samples whose along-track variance and autocorrelation set the wind's fluctuation during the roll (an Ornstein-Uhlenbeck process per sample); 0 = a constant wind per sample [s]. Range [0, 3600]. Default 300.0.
      process_window_s: 300.0
      # Longest correlation time the wind's fluctuation is given (a longer one is the constant part's) [s]. Range [1, 3600]. Default 120.0.
      process_max_time_s: 120.0
      # Mean track wind assumed when wind is stale or missing, positive = tailwind [m/s]. Range [-30, 30]. Default 0.0.
      fallback_mean_mps: 0.0
      # Standard deviation of the fallback track wind, wide on purpose [m/s]. Range [0.5, 30]. Default 6.0.
      fallback_sigma_mps: 6.0
      # The fallback wind is truncated to +/- this [m/s]. Range [1, 60]. Default 15.0.
      fallback_limit_mps: 15.0

    # Release validation and the release-topic STALE timer.
    release:
      # No release for this long turns the release diagnostics STALE [s]. Range [1, 86400]. Default 300.0.
      stale_after_s: 300.0
      # A release stamped further than this in the future is rejected [s]. Range [0, 600]. Default 5.0.
      future_tolerance_s: 5.0
      # A release stamped longer than this before it is received is rejected (old_stamp): its cut is already well down the hump; 0 = no limit, for replaying recorded days to a live node; otherwise at least 1 [s]. Range [0, 86400]. Default 60.0.
      max_age_s: 60.0
      # Recent cuts kept for duplicate detection and measurement matching [-]. Range [8, 100000]. Default 256.
      history: 256

    # Decision limits: coupling speed, arrival probability, retarders, catch-up headway.
    decision:
      # Largest acceptable coupling speed, 1.5 m/s is about 5 km/h [m/s]. Range [0.1, 10]. Default 1.5.
      max_coupling_speed_mps: 1.5
      # OVERSPEED_RISK when P(coupling speed > limit) exceeds this [-]. Range [0, 1]. Default 0.05.
      max_overspeed_probability: 0.05
      # STALL_RISK when P(stopping before the coupling chainage) exceeds this [-]. Range [0, 1]. Default 0.01.
      max_stall_probability: 0.01
      # LOW_ARRIVAL_PROBABILITY when P(reaching the coupling chainage) is below this [-]. Range [0, 1]. Default 0.95.
      min_arrival_probability: 0.95
      # Exit speed of the retarders at each braking position: master, group, track; a faster cut leaves a retarder at it, and predictions downstream assume it [m/s]. Range [0.3, 15]. Default [3.5, 3.0, 2.5].
      retarder_exit_speeds_mps: [3.5, 3.0, 2.5]
      # Time to throw a switch between two cuts whose routes part there [s]. Range [0, 10]. Default 1.0.
      switch_throw_time_s: 1.0
      # CATCH_UP_RISK when the P5 time gap to the preceding cut is below this: at the parting switch, its arrival less the preceding cut's clearing and the throw time; on the same track, its arrival at the coupling point less the preceding cut's [s]. Range [0, 600]. Default 2.0.
      min_headway_s: 2.0
      # Lowest exit speed each braking position (master, group, track) can hold a cut to without stopping it: the advised exit-speed window starts there at the lowest [m/s]. Range [0, 15]. Default [1.0, 1.0, 0.5].
      retarder_min_exit_speed_mps: [1.0, 1.0, 0.5]
      # Highest exit speed each braking position (master, group, track) is advised: the window ends there at the highest (a retarder never accelerates a cut) [m/s]. Range [0.3, 15]. Default [6.0, 5.0, 4.0].
      retarder_max_exit_speed_mps: [6.0, 5.0, 4.0]
      # Energy a retarder of each braking position (master, group, track) can remove from one cut, rotating share included; a cut it cannot bring down to the advice leaves faster, and the retarder before it is advised so that this rarely happens [J]. Range [0, 100000000]. Default [1500000.0, 1200000.0, 800000.0].
      retarder_energy_capacity_j: [1500000.0, 1200000.0, 800000.0]
      # Standard deviation of each braking position's (master, group, track) exit speed about the advised one: the windows and the downstream predictions include it [m/s]. Range [0, 2]. Default [0.2, 0.15, 0.1].
      retarder_control_sigma_mps: [0.2, 0.15, 0.1]
      # RETARDER_CANNOT_REACH when P(entry speed < advised exit speed) exceeds this at a retarder; also the share of cuts an earlier retarder may leave unable to reach the later retarder's window, or faster than it can brake to its window [-]. Range [0, 1]. Default 0.1.
      max_cannot_reach_probability: 0.1
      # Advised exit speed inside a feasible window: highest (throughput: the highest speed meeting the overspeed bound that the cut reaches), middle, lowest, or fixed (decision.retarder_exit_speeds_mps, the baseline without advice) [-]. Default "highest".
      advice_policy: "highest"
      # Advised exit speed where no speed meets both bounds (NO_FEASIBLE_EXIT_SPEED): protect_coupling (the window's upper end, the overspeed bound) or avoid_stall (its lower end, the stall bound) [-]. Default "protect_coupling".
      empty_window_policy: "protect_coupling"

    # Track fill: where each cut couples, between occupancy reports.
    track:
      # A cut's coupling point lies this far short of the last standing wagon [m]. Range [0, 100]. Default 5.0.
      safety_margin_m: 5.0
      # Length of one wagon over its couplers: a coupled cut shortens its track's free length by wagon_count times this [m]. Range [5, 40]. Default 14.0.
      wagon_length_m: 14.0
      # A track whose last occupancy report is older than this is TRACK_FILL_STALE [s]. Range [1, 86400]. Default 900.0.
      stale_after_s: 900.0
      # Time after a cut stops short on its track until the yard closes the gap (the trimmer pushes it onto the standing wagons): a cut behind it couples on its rear only if it gets there before then; 86400 for a yard that leaves gaps open [s]. Range [1, 86400]. Default 300.0.
      trim_after_s: 300.0
      # The yard closes a track to new cuts while its free length is below this (a full track waits for its pull-out): a cut released to a track whose estimate, less the cuts on their way ahead of it, leaves less than this or less than the cut's own length says the track was pulled out since its last report: the envelope is TRACK_FILL_STALE and its windows must hold with half the samples coupling on the emptied track; 0 (the default) checks the cut's length only [m]. Range [0, 5000]. Default 0.0.
      closed_below_m: 0.0
      # Share of a track's length from its clearance point to its end assumed free while no occupancy report was ever received (TRACK_FILL_UNKNOWN) [-]. Range [0, 1]. Default 0.5.
      unknown_free_share: 0.5
      # Prior standard deviation of where a cut couples about its predicted coupling point (the track fill estimate's error): each sample couples at its own offset, so the coupling-point speeds, times and arrival carry it; the coupling readings (detector coupling_point, at the chainage where the cut coupled) refine it [m]. Range [0, 500]. Default 10.0.
      coupling_sigma_m: 10.0
      # Weight of track.coupling_sigma_m, in coupling readings: a sample draws its offset from the prior with this weight against the readings kept, else one of the readings' errors [-]. Range [0, 100000]. Default 10.
      coupling_prior_readings: 10
      # Latest coupling readings whose errors (the coupling chainage read less the predicted one) the samples' coupling offsets are drawn from [-]. Range [1, 100000]. Default 200.
      coupling_error_window: 200

    # Online rollability update: a measured speed refines the cut's prediction ahead.
    update:
      # Publish an updated envelope (UPDATED_FROM_MEASUREMENT) after each measured speed of a cut, for the chainages ahead of the detector [-]. Default true.
      enabled: true
      # Standard deviation of a detector's speed error, the likelihood of the update [m/s]. Range [0.005, 2]. Default 0.05.
      detector_sigma_mps: 0.05
      # Standard deviation of the model's own error at a detector, which no sample represents: added in quadrature to the detector's error in the likelihood, and kept in the speed the posterior rolls on from [m/s]. Range [0, 2]. Default 0.05.
      model_sigma_mps: 0.05
      # Kernel share of the posterior f_eq spread by which each resampled f_eq is jittered (mean and variance kept), so duplicated samples part [-]. Range [0, 0.9]. Default 0.2.
      resistance_jitter: 0.2

    # Authenticated messages (EN 50159; README "Security"): key files, the time window,
    # and the explicit mode that accepts unauthenticated messages. All read-only: the parameter
    # services are open to anyone on the DDS domain.
    security:
      # Refuse every input message without an authentication code; false is the explicit mode that accepts them (the node says so with a WARN diagnostic) [-]. Default true. Read-only.
      require_authentication: true
      # Path of the trusted-keys file: the public keys of the sources whose messages the node accepts (hump-predictor keys); must not be writable by group or others; empty = none (only with require_authentication false) [-]. Default "". Read-only.
      trusted_keys_file: ""
      # Path of the node's own signing key file, which signs every envelope (hump-predictor keys); must be readable by its owner only (mode 600); empty = envelopes unauthenticated (only with require_authentication false) [-]. Default "". Read-only.
      signing_key_file: ""
      # An authenticated release or speed measurement stamped longer than this before it is received is refused (stale); occupancy is a state, and old wind is flagged WIND_STALE; 0 = no limit, for replaying recorded days to a live node [s]. Range [0, 86400]. Default 120.0. Read-only.
      max_age_s: 120.0
      # An authenticated message stamped further than this in the future is refused (future) [s]. Range [0, 600]. Default 5.0. Read-only.
      future_tolerance_s: 5.0

    # Seasonal resistance calibration. Locked by default: anyone on the DDS domain can call
    # set_parameters (docs/security.md). With locked: false, update it at runtime with
    # set_parameters: switch calibration.active_season, replace one season's values
    # (atomically), or set calibration.file to a season YAML written by
    # `hump-predictor calibrate`.
    calibration:
      # Seasons that have a calibration; each gets calibration.<season>.* parameters [-]. Default ["winter", "spring", "summer", "autumn"]. Read-only.
      seasons: ["winter", "spring", "summer", "autumn"]
      # Refuse every runtime change of the calibration.* parameters through set_parameters (anyone on the DDS domain can call it; see docs/security.md); false is the explicit unlock that allows runtime season switches and updates [-]. Default true. Read-only.
      locked: true
      # Season whose calibration is used for the next release [-]. Default "summer".
      active_season: "summer"
      # Path of a season calibration YAML (see config/season_example.yaml), put in force for its season at start-up (a bad file: exit 2) and, on an unlocked node, when set at run time; empty = none [-]. Default "".
      file: ""
      # LOADING_UNKNOWN cuts draw f_eq from a mixture of the loaded and empty priors with this loaded share, widened to 10 % above the wider prior [-]. Range [0, 1]. Default 0.5.
      unknown_loaded_share: 0.5
      winter:
        # Identifier of the winter calibration, stamped on every envelope [-]. Default "default-winter".
        calibration_id: "default-winter"
        # Mean equivalent resistance f_eq of empty cuts in winter [permille]. Range [0, 30]. Default 2.6.
        empty_resistance_mean_permille: 2.6
        # Standard deviation of f_eq of empty cuts in winter [permille]. Range [0, 10]. Default 0.8.
        empty_resistance_std_permille: 0.8
        # Mean equivalent resistance f_eq of loaded cuts in winter [permille]. Range [0, 30]. Default 1.8.
        loaded_resistance_mean_permille: 1.8
        # Standard deviation of f_eq of loaded cuts in winter [permille]. Range [0, 10]. Default 0.5.
        loaded_resistance_std_permille: 0.5
      spring:
        # Identifier of the spring calibration, stamped on every envelope [-]. Default "default-spring".
        calibration_id: "default-spring"
        # Mean equivalent resistance f_eq of empty cuts in spring [permille]. Range [0, 30]. Default 2.1.
        empty_resistance_mean_permille: 2.1
        # Standard deviation of f_eq of empty cuts in spring [permille]. Range [0, 10]. Default 0.7.
        empty_resistance_std_permille: 0.7
        # Mean equivalent resistance f_eq of loaded cuts in spring [permille]. Range [0, 30]. Default 1.5.
        loaded_resistance_mean_permille: 1.5
        # Standard deviation of f_eq of loaded cuts in spring [permille]. Range [0, 10]. Default 0.45.
        loaded_resistance_std_permille: 0.45
      summer:
        # Identifier of the summer calibration, stamped on every envelope [-]. Default "default-summer".
        calibration_id: "default-summer"
        # Mean equivalent resistance f_eq of empty cuts in summer [permille]. Range [0, 30]. Default 1.9.
        empty_resistance_mean_permille: 1.9
        # Standard deviation of f_eq of empty cuts in summer [permille]. Range [0, 10]. Default 0.67.
        empty_resistance_std_permille: 0.67
        # Mean equivalent resistance f_eq of loaded cuts in summer [permille]. Range [0, 30]. Default 1.3.
        loaded_resistance_mean_permille: 1.3
        # Standard deviation of f_eq of loaded cuts in summer [permille]. Range [0, 10]. Default 0.4.
        loaded_resistance_std_permille: 0.4
      autumn:
        # Identifier of the autumn calibration, stamped on every envelope [-]. Default "default-autumn".
        calibration_id: "default-autumn"
        # Mean equivalent resistance f_eq of empty cuts in autumn [permille]. Range [0, 30]. Default 2.2.
        empty_resistance_mean_permille: 2.2
        # Standard deviation of f_eq of empty cuts in autumn [permille]. Range [0, 10]. Default 0.7.
        empty_resistance_std_permille: 0.7
        # Mean equivalent resistance f_eq of loaded cuts in autumn [permille]. Range [0, 30]. Default 1.5.
        loaded_resistance_mean_permille: 1.5
        # Standard deviation of f_eq of loaded cuts in autumn [permille]. Range [0, 10]. Default 0.45.
        loaded_resistance_std_permille: 0.45
