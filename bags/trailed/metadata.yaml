rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    vibtx.command: vibtx simulate trailed --profile C --speed 2.0 --duration 20 
      --rate 500 --seed 3 --noise 0.02 --out bags/trailed
    vibtx.simulate: '{"config": "trailed", "config_sha256": "bb03eec634d7781505aa809563263cc81759d461b195ec7fefda06df47083b42",
      "duration": 20.0, "gravity": 0.0, "hitch_band": [0.5, 30.0], "hitch_force_rms":
      0.0, "hitch_torque_rms": 0.0, "input_noise_rms": 0.0, "method": "modal", "model":
      "trailed", "model_sha256": "b5db47ef88b439a590a0e73086c558824e887df0cd135fca18f4aacca92ac399",
      "noise_rms": 0.02, "offsets": {"front_wheel": 0.0, "rear_wheel": 2.84, "trailer_wheel":
      7.29}, "perturb": {}, "profile_class": "C", "rate": 500.0, "reduced": false,
      "seed": 3, "speed": 2.0, "start_time": 0.0, "substeps": 4, "track_origin_time":
      0.0, "warmup": 16.11024119758019}'
  duration:
    nanoseconds: 19998000000
  files:
  - duration:
      nanoseconds: 19998000000
    message_count: 40000
    path: trailed.mcap
    starting_time:
      nanoseconds_since_epoch: 0
  message_count: 40000
  relative_file_paths:
  - trailed.mcap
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
      name: /trailer_wheel/accel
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
