# The single route of hump_predictor 0.1 as a one-track yard: the paper's 60 m section, the
# first retarder, a switch zone, the second retarder and the classification track, 400 m in
# all. The clearance point is at 240 m; with 100 m of free track (and no margin) the
# coupling point is at 340 m, the old fixed coupling chainage.
yard:
  name: single_route
  sections:
  - {name: route, parent: null, length_m: 60.0, gradient_permille: 18.0}
  - name: s2
    parent: route
    length_m: 30.0
    gradient_permille: 12.0
    points:
    - {name: retarder_1_entry, kind: retarder, position: master, at_m: 0.0}
  - name: s3
    parent: s2
    length_m: 60.0
    gradient_permille: 8.0
    extra_resistance_permille: 0.5
    points:
    - {name: retarder_1_exit, kind: marker, at_m: 0.0}
    - {name: switch_1, kind: marker, at_m: 10.0}
    - {name: switch_2, kind: marker, at_m: 40.0}
  - {name: s4, parent: s3, length_m: 10.0, gradient_permille: 6.0}
  - name: s5
    parent: s4
    length_m: 40.0
    gradient_permille: 2.0
    points:
    - {name: retarder_2_entry, kind: retarder, position: track, at_m: 0.0}
  - name: s6
    parent: s5
    length_m: 60.0
    gradient_permille: 1.5
    extra_resistance_permille: 0.3
    points:
    - {name: switch_3, kind: marker, at_m: 10.0}
    - {name: switch_4, kind: clearance, at_m: 40.0}
  - {name: s7, parent: s6, length_m: 140.0, gradient_permille: 1.2, track: '1'}
