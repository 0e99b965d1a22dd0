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
      name: /hitch/wrench
      type: geometry_msgs/msg/WrenchStamped
      serialization_format: cdr
      offered_qos_profiles: []
      type_description_hash: RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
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
  - rear_mounted_0.mcap
  files:
  - path: rear_mounted_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 119996000000
    message_count: 120000
  custom_data:
    vibtx.simulate: '{"accel_bias": 0.0, "config": "rear_mounted", "config_sha256":
      "c0c41e3b62bab192c3dd17d12dad3c02fdabb48b3d794ecd6b6b598d7fdc897f", "duration":
      120.0, "force_noise_rms": 0.0, "gravity": 0.0, "hitch_band": [0.5, 30.0], "hitch_force_rms":
      500.0, "hitch_torque_rms": 0.0, "input_noise_rms": 0.0, "method": "modal", "model":
      "rear_mounted", "model_sha256": "732a9e1f6abf21d523860837762742657bd080c6cb664645c0e16ead4bd1d985",
      "noise_rms": 0.02, "offsets": {"front_wheel": 0.0, "rear_wheel": 2.84}, "perturb":
      {}, "profile_class": "C", "rate": 250.0, "reduced": false, "seed": 2, "sensors":
      "ideal", "simulated": "rear_mounted", "speed": 2.0, "start_time": 0.0, "substeps":
      4, "track_origin_time": 0.0, "warmup": 16.646253425245725}'
    vibtx.command: vibtx simulate rear_mounted --profile C --speed 2.0 --duration
      120 --rate 250 --hitch-force 500 --seed 2 --noise 0.02 --out bags/rear_mounted
  ros_distro: jazzy
