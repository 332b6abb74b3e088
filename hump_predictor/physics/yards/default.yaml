# The embedded default yard: a medium 1520 mm hump with 8 classification tracks.
#
# A tree of sections from the release point (the crest) to each classification track.
# Lengths and chainages in metres, gradients and resistances in per mille (18 means
# 18 permille, never 0.018), positive downhill. Curves add 700/R permille over their
# length (1520 mm traction calculation rules). A section whose children part ends in a
# switch, named by `switch`; a section without children is a classification track,
# named by `track`. Points lie on their section, `at_m` metres from its start.
#
# Layout: hump (60 m, 18 permille) -> master retarder and the rollability measurement
# section (two detectors 50 m apart) -> switch_1 -> two bundles, each with its group
# retarder -> switch_2a/b -> four fans -> switch_3a1..b2 -> 8 track entries (clearance
# point) -> tracks 1..8 with a track retarder 15 m in. Three braking positions: master,
# group and track retarders; a radar ahead of each, and one 10 m behind each group and
# track retarder (its exit speed: without it the next reading mixes the retarder's control
# error with the cut's rollability). Geometry is illustrative: replace it with a survey of
# your own yard.
yard:
  name: default
  sections:
  - name: hump
    parent: null
    length_m: 60.0
    gradient_permille: 18.0
    points:
    - {name: master_radar, kind: detector, at_m: 50.0}
  - name: master_zone
    parent: hump
    length_m: 80.0
    gradient_permille: 10.0
    switch: switch_1
    points:
    - {name: master_retarder, kind: retarder, position: master, at_m: 0.0}
    - {name: rollability_1, kind: detector, at_m: 25.0}
    - {name: rollability_2, kind: detector, at_m: 75.0}
  - name: bundle_a
    parent: master_zone
    length_m: 80.0
    gradient_permille: 4.0
    extra_resistance_permille: 0.5
    switch: switch_2a
    curves:
    - {radius_m: 250.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: group_radar_a, kind: detector, at_m: 30.0}
    - {name: group_retarder_a, kind: retarder, position: group, at_m: 40.0}
    - {name: group_exit_radar_a, kind: detector, at_m: 50.0}
  - name: fan_a1
    parent: bundle_a
    length_m: 70.0
    gradient_permille: 2.0
    extra_resistance_permille: 0.5
    switch: switch_3a1
    curves:
    - {radius_m: 200.0, length_m: 25.0, at_m: 0.0}
  - name: fan_a2
    parent: bundle_a
    length_m: 70.0
    gradient_permille: 2.0
    extra_resistance_permille: 0.5
    switch: switch_3a2
    curves:
    - {radius_m: 200.0, length_m: 25.0, at_m: 0.0}
  - name: bundle_b
    parent: master_zone
    length_m: 80.0
    gradient_permille: 4.0
    extra_resistance_permille: 0.5
    switch: switch_2b
    curves:
    - {radius_m: 250.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: group_radar_b, kind: detector, at_m: 30.0}
    - {name: group_retarder_b, kind: retarder, position: group, at_m: 40.0}
    - {name: group_exit_radar_b, kind: detector, at_m: 50.0}
  - name: fan_b1
    parent: bundle_b
    length_m: 70.0
    gradient_permille: 2.0
    extra_resistance_permille: 0.5
    switch: switch_3b1
    curves:
    - {radius_m: 200.0, length_m: 25.0, at_m: 0.0}
  - name: fan_b2
    parent: bundle_b
    length_m: 70.0
    gradient_permille: 2.0
    extra_resistance_permille: 0.5
    switch: switch_3b2
    curves:
    - {radius_m: 200.0, length_m: 25.0, at_m: 0.0}
  - name: entry_1
    parent: fan_a1
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_1, kind: clearance, at_m: 35.0}
  - name: track_1
    parent: entry_1
    length_m: 650.0
    gradient_permille: 0.6
    track: '1'
    points:
    - {name: track_radar_1, kind: detector, at_m: 5.0}
    - {name: track_retarder_1, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_1, kind: detector, at_m: 25.0}
  - name: entry_2
    parent: fan_a1
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_2, kind: clearance, at_m: 35.0}
  - name: track_2
    parent: entry_2
    length_m: 720.0
    gradient_permille: 0.6
    track: '2'
    points:
    - {name: track_radar_2, kind: detector, at_m: 5.0}
    - {name: track_retarder_2, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_2, kind: detector, at_m: 25.0}
  - name: entry_3
    parent: fan_a2
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_3, kind: clearance, at_m: 35.0}
  - name: track_3
    parent: entry_3
    length_m: 780.0
    gradient_permille: 0.6
    track: '3'
    points:
    - {name: track_radar_3, kind: detector, at_m: 5.0}
    - {name: track_retarder_3, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_3, kind: detector, at_m: 25.0}
  - name: entry_4
    parent: fan_a2
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_4, kind: clearance, at_m: 35.0}
  - name: track_4
    parent: entry_4
    length_m: 850.0
    gradient_permille: 0.6
    track: '4'
    points:
    - {name: track_radar_4, kind: detector, at_m: 5.0}
    - {name: track_retarder_4, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_4, kind: detector, at_m: 25.0}
  - name: entry_5
    parent: fan_b1
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_5, kind: clearance, at_m: 35.0}
  - name: track_5
    parent: entry_5
    length_m: 850.0
    gradient_permille: 0.6
    track: '5'
    points:
    - {name: track_radar_5, kind: detector, at_m: 5.0}
    - {name: track_retarder_5, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_5, kind: detector, at_m: 25.0}
  - name: entry_6
    parent: fan_b1
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_6, kind: clearance, at_m: 35.0}
  - name: track_6
    parent: entry_6
    length_m: 780.0
    gradient_permille: 0.6
    track: '6'
    points:
    - {name: track_radar_6, kind: detector, at_m: 5.0}
    - {name: track_retarder_6, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_6, kind: detector, at_m: 25.0}
  - name: entry_7
    parent: fan_b2
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_7, kind: clearance, at_m: 35.0}
  - name: track_7
    parent: entry_7
    length_m: 720.0
    gradient_permille: 0.6
    track: '7'
    points:
    - {name: track_radar_7, kind: detector, at_m: 5.0}
    - {name: track_retarder_7, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_7, kind: detector, at_m: 25.0}
  - name: entry_8
    parent: fan_b2
    length_m: 40.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    curves:
    - {radius_m: 200.0, length_m: 20.0, at_m: 0.0}
    points:
    - {name: clearance_8, kind: clearance, at_m: 35.0}
  - name: track_8
    parent: entry_8
    length_m: 650.0
    gradient_permille: 0.6
    track: '8'
    points:
    - {name: track_radar_8, kind: detector, at_m: 5.0}
    - {name: track_retarder_8, kind: retarder, position: track, at_m: 15.0}
    - {name: track_exit_radar_8, kind: detector, at_m: 25.0}
