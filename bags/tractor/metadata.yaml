rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    vibtx.command: vibtx simulate tractor --profile C --speed 2.0 --duration 20 
      --rate 500 --seed 1 --noise 0.02 --out bags/tractor
    vibtx.simulate: '{"config": "tractor", "config_sha256": "01ea4939563b209cead53ff820674b28bc0bcf4ca37762bf071da8f78d75d8e8",
      "duration": 20.0, "gravity": 0.0, "hitch_band": [0.5, 30.0], "hitch_force_rms":
      0.0, "hitch_torque_rms": 0.0, "input_noise_rms": 0.0, "method": "dense", "model":
      "tractor", "model_sha256": "4ba76dd1825a138dc0de9ec83d8b52c18bc9e459e92f7cb595c87d56e5a4d569",
      "noise_rms": 0.02, "offsets": {"front_wheel": 0.0, "rear_wheel": 2.84}, "perturb":
      {}, "profile_class": "C", "rate": 500.0, "reduced": false, "seed": 1, "speed":
      2.0, "start_time": 0.0, "substeps": 4, "track_origin_time": 0.0, "warmup": 8.556039454213051}'
  duration:
    nanoseconds: 19998000000
  files:
  - duration:
      nanoseconds: 19998000000
    message_count: 30000
    path: tractor.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 30000
  relative_file_paths:
  - tractor.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 0
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 10000
    topic_metadata:
      name: /front_wheel/accel
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 10000
    topic_metadata:
      name: /rear_wheel/accel
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 10000
    topic_metadata:
      name: /seat/accel
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9
