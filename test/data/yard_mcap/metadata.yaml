rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 86777000000000
  files:
  - duration:
      nanoseconds: 86777000000000
    message_count: 1191
    path: yard_mcap.mcap
    starting_time:
      nanoseconds_since_epoch: 1767592800000000000
  message_count: 1191
  relative_file_paths:
  - yard_mcap.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1767592800000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 971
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
        RIHS01_959caa7ddbdbb3538381c362411f77bd0fd3b6843396bc99b60305c2a8297e9c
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
        RIHS01_91cb8894e16fd57f22d897002078b06dee421c58eefbd65e3ac66b9568061f53
  - message_count: 154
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
        RIHS01_91a5f24e5912d75438d0a06cbf2e506b4f413bb8468e9b9baaa4d05427152d25
  - message_count: 35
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
        RIHS01_e83301126e8806d20024d90df83ad7dd7a2e1858072f75ff3578a72579b5837e
  version: 9
