rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 86777000000000
  files:
  - duration:
      nanoseconds: 86777000000000
    message_count: 1336
    path: yard_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1767592800000000000
  message_count: 1336
  relative_file_paths:
  - yard_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767592800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1116
    topic_metadata:
      name: /wind
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 200
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: best_effort
      serialization_format: cdr
      type: hump_predictor_msgs/msg/WindObservation
      type_description_hash: 
        RIHS01_a14624e4609595b7fc5a2ef695e7016a50a5f0de7ddec14fac255a876ec036ac
  - message_count: 37
    topic_metadata:
      name: /track_occupancy
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 100
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: hump_predictor_msgs/msg/TrackOccupancy
      type_description_hash: 
        RIHS01_354bd4d1a3bd5a6fcf31bfa40876db0b8dc62c48cc00f15108a9b683bb5db3d1
  - message_count: 31
    topic_metadata:
      name: /release
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: hump_predictor_msgs/msg/ReleaseEvent
      type_description_hash: 
        RIHS01_5f16b2fc9fdc4eabe0097aeeefbea384eca6f7ac9ff8b4ead3cbea604a3c8bcc
  - message_count: 152
    topic_metadata:
      name: /measured_speed
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 0
          sec: 0
        depth: 1000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 0
          sec: 0
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 0
          sec: 0
        reliability: reliable
      serialization_format: cdr
      type: hump_predictor_msgs/msg/SpeedMeasurement
      type_description_hash: 
        RIHS01_d0d2acc6b1af97be212da85bd4e3856997a8b8f498096d97f18140eb76d378ef
  version: 9
