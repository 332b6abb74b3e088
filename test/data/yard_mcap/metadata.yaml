rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 86747000000000
  files:
  - duration:
      nanoseconds: 86747000000000
    message_count: 934
    path: yard_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1767592800000000000
  message_count: 934
  relative_file_paths:
  - yard_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767592800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 799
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
  - message_count: 30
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
        RIHS01_03dd1e37005b9f86b8b628aada664afd65fc1c0d310f4fb02502863c25750080
  - message_count: 105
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
