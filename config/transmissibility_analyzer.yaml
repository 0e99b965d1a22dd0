# ROS 2 parameters file for the transmissibility_analyzer node:
#   ros2 run vibtx_ros transmissibility_analyzer --ros-args \
#       --params-file config/transmissibility_analyzer.yaml -p bag_path:=/data/run1
transmissibility_analyzer:
  ros__parameters:
    # Coupled model whose input declarations name the topics and fields to read.
    model_config: rear_mounted.yaml
    # Bag (folder or .mcap/.db3 file). '' = live mode: subscribe to the topics
    # (e.g. beside `ros2 bag play`) and republish the estimate every update_period.
    bag_path: ''
    # Bag mode: report folder (report.json, frf_*.csv, *.png).
    output_dir: vibtx_report
    # Welch segment length, s: frequency resolution 1/segment_length Hz (16 s -> 0.0625 Hz).
    segment_length: 16.0
    # Segment overlap (Hann window: 0.5-0.67).
    overlap: 0.5
    # Longest stamp gap bridged by interpolation, s; longer gaps are never bridged.
    max_gap: 0.05
    # A 1/3-octave band is flagged when |magnitude error| > error_db dB and coherence > coherence_min.
    error_db: 1.5
    coherence_min: 0.9
    # 'auto': use a recorded seat/accel_predicted when the bag has it, else predict offline.
    prediction: auto
    # Daily exposure duration for A(8) and VDV(8), s.
    exposure_time: 28800.0
    # Bag mode: stay up this long after publishing the (transient-local) summary, s.
    linger: 2.0
    # Live mode: estimate period and analysed history, s.
    update_period: 5.0
    window: 300.0
