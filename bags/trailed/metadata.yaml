rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 119996000000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 120000
  topics_with_message_count:
  - topic_metadata:
      name: /front_wheel/accel
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 30000
  - topic_metadata:
      name: /rear_wheel/accel
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 30000
  - topic_metadata:
      name: /trailer_wheel/accel
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 30000
  - topic_metadata:
      name: /seat/accel
      type: sensor_msgs/msg/Imu
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
    message_count: 30000
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - trailed_0.mcap
  files:
  - path: trailed_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 119996000000
    message_count: 120000
  custom_data:
    vibtx.simulate: '{"accel_bias": 0.0, "config": "trailed", "config_sha256": "bb03eec634d7781505aa809563263cc81759d461b195ec7fefda06df47083b42",
      "duration": 120.0, "force_noise_rms": 0.0, "gravity": 0.0, "hitch_band": [0.5,
      30.0], "hitch_force_rms": 0.0, "hitch_torque_rms": 0.0, "input_noise_rms": 0.0,
      "method": "modal", "model": "trailed", "model_sha256": "6a3658b0c907fdb3cac57a28a430f6fa1432b57211cf17a9129d1726522a097e",
      "noise_rms": 0.02, "offsets": {"front_wheel": 0.0, "rear_wheel": 2.84, "trailer_wheel":
      7.29}, "perturb": {}, "profile_class": "C", "rate": 250.0, "reduced": false,
      "seed": 3, "sensors": "ideal", "simulated": "trailed", "speed": 2.0, "start_time":
      0.0, "substeps": 4, "track_origin_time": 0.0, "warmup": 16.11024119440735}'
    vibtx.command: vibtx simulate trailed --profile C --speed 2.0 --duration 120 --rate
      250 --seed 3 --noise 0.02 --out bags/trailed
  ros_distro: jazzy
