rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    hysteresis_control.composed: 'false'
    hysteresis_control.config_file: '"config/example_7_1.yaml"'
    hysteresis_control.duration_s: '7.0'
    hysteresis_control.extra_ros_args: '[]'
    hysteresis_control.mode: '"lockstep"'
    hysteresis_control.package_version: '"0.1.0"'
    hysteresis_control.parameters: '{"actuator_plant": {"actuator.alpha": 1.0, "actuator.b1":
      0.345, "actuator.backlash_slope": 1.0, "actuator.backlash_width": 0.2, "actuator.c":
      3.1635, "actuator.command_max": 10.0, "actuator.command_min": -10.0, "actuator.initial_contact":
      "centre", "actuator.model": "duhem", "actuator.pi_thresholds": [0.0, 0.2, 0.4,
      0.6, 0.8], "actuator.pi_weights": [1.0, 0.4, 0.3, 0.2, 0.1], "actuator.slew_limit":
      1.0, "actuator.v0": 0.0, "command_timeout": 0.1, "duration": 0.0, "executor":
      "auto", "lockstep_timeout": 2.0, "mode": "lockstep", "observers": 0, "peers.compensator":
      "drnn_compensator", "peers.controller": "gnnc_controller", "peers.plant": "actuator_plant",
      "plant.continuous": false, "plant.delay": 1, "plant.denominator": [1.0, -1.9948,
      0.99478], "plant.gain": 1e-07, "plant.numerator": [5.4735, 5.464], "realtime_priority":
      0, "safe_command": 0.0, "start_delay": 0.5, "ts": 0.001}, "drnn_compensator":
      {"checkpoint.file": "", "checkpoint.period": 10.0, "compensator.kind": "drnn",
      "drnn.anticipate": true, "drnn.command_limit": 1000.0, "drnn.diverge_residual":
      0.5, "drnn.diverge_steps": 200, "drnn.du_max": 0.1, "drnn.init_weight": 1e-05,
      "drnn.learning_rule": "normalised", "drnn.mu": 1.0, "drnn.n_hidden": 7, "drnn.omega":
      0.9, "drnn.safety": 0.3, "drnn.weight_limit": 100.0, "executor": "auto", "fallback.gain":
      1.0, "fallback.holdoff": 1.0, "inverse.alpha": 1.0, "inverse.b1": 0.345, "inverse.c":
      3.1635, "mode": "lockstep", "observers": 0, "peers.compensator": "drnn_compensator",
      "peers.controller": "gnnc_controller", "peers.plant": "actuator_plant", "realtime_priority":
      0, "ts": 0.001}, "drnn_identifier": {"identifier.command_topic": "u", "identifier.learning_rate":
      "normalised", "identifier.mu": 1.6, "identifier.n_hidden": 5, "identifier.report_samples":
      6283, "identifier.theta": 40.0, "identifier.variant": "fixed"}, "gnnc_controller":
      {"checkpoint.file": "", "checkpoint.period": 10.0, "controller.kind": "gnnc",
      "executor": "auto", "gnnc.beta": 2.0, "gnnc.c_max": 100.0, "gnnc.gamma": 0.1,
      "gnnc.h_hat0": 1.0, "gnnc.h_max": 10.0, "gnnc.h_min": 0.01, "gnnc.k_a": 2000.0,
      "gnnc.k_d": 100.0, "gnnc.k_sl": 10.0, "gnnc.lam": 20.0, "gnnc.order": 2, "gnnc.phi":
      0.005, "gnnc.psi": 0.2, "gnnc.region_nodes": [11.0], "gnnc.theta": 2.0, "gnnc.truncation":
      4, "mode": "lockstep", "observers": 0, "peers.compensator": "drnn_compensator",
      "peers.controller": "gnnc_controller", "peers.plant": "actuator_plant", "pid.derivative_filter":
      0.0, "pid.k_d": 0.0, "pid.k_i": 0.0, "pid.k_p": 1.0, "pid.tracking_time": 0.05,
      "realtime_priority": 0, "reference.amplitude": 1.0, "reference.bandwidth": 2.0,
      "reference.components": 12, "reference.duration": 20.0, "reference.dwell": 2.0,
      "reference.f0": 0.05, "reference.f1": 0.5, "reference.fade_in": 2.0, "reference.kind":
      "sine", "reference.levels": [0.0, 0.5, -0.3, 0.8, 0.2], "reference.omega": 1.0,
      "reference.omegas": [1.0, 0.3333333333333333], "reference.rise": 0.5, "reference.seed":
      0, "reference.source": "internal", "reference.weights": [0.5, 0.5], "ts": 0.001}}'
    hysteresis_control.recorder: '{"namespace": "/", "topics": ["/reference", "/y",
      "/w", "/u", "/v", "/tracking_error", "/compensation_error", "/sliding_surface",
      "/modulation", "/loop_stats", "/clock"]}'
    hysteresis_control.ts: '0.001'
  duration:
    nanoseconds: 6999000000
  files:
  - duration:
      nanoseconds: 6999000000
    message_count: 70006
    path: reference_example_7_1.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 70006
  relative_file_paths:
  - reference_example_7_1.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1
    topic_metadata:
      name: /run_info
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 7000
    topic_metadata:
      name: /reference
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /y
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /w
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /u
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /v
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /tracking_error
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /compensation_error
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /sliding_surface
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 7000
    topic_metadata:
      name: /modulation
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 5
    topic_metadata:
      name: /loop_stats
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 1
        durability: transient_local
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/String
      type_description_hash: 
        RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18
  - message_count: 7000
    topic_metadata:
      name: /clock
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 10000
        durability: volatile
        history: keep_last
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: rosgraph_msgs/msg/Clock
      type_description_hash: 
        RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
  version: 9
