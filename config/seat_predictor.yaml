# ROS 2 parameters file for the seat_predictor node:
#   ros2 run vibtx_ros seat_predictor --ros-args --params-file config/seat_predictor.yaml
# Units are SI; every parameter is also declared with a description and range
# (see `ros2 param describe /seat_predictor <name>` on a ROS install), all generated from
# vibtx_ros.engine.predictor.NODE_SETTINGS; `vibtx predict` takes the same names as options
# (--fs, --block, --max-gap-s ...). Only max_latency_s, max_gap_s, on_silent, exposure_s,
# diagnostics_period and frame_id can change while the node runs; the others are read-only.
# A run-time change of on_silent or exposure_s is a WARN on the log and is stated in every
# /diagnostics message from then on (it changes what the node promises).
# Keyed `/**/seat_predictor`: the file applies to the node in any namespace (/veh1 ...);
# a key for another node name in the file is named in a WARN at start.
# The names used before issue 12 are still taken for one release, with a warning (aliases,
# before issue 12: sample_rate, block_size, max_latency, max_gap, exposure_time, dc_window).
/**/seat_predictor:
  ros__parameters:
    # Coupled model: a file in the installed share/vibtx_ros/config or a path. Its `inputs`
    # block declares the input topics (front_wheel/accel, rear_wheel/accel, hitch/wrench ...).
    # rear_mounted.yaml carries the implement on the hydraulic lift (oil columns), the model
    # the README recommends: the oil is most of a locked linkage's compliance ("Lift
    # hydraulics"); rear_mounted_steel.yaml is the paper's steel lift.
    model_config: rear_mounted.yaml
    # Measured FRFs (UFF 58) from each input DoF to the seat; '' = use the model's FRFs.
    frf_file: ''
    # Processing grid, Hz (200-10000). Inputs are placed on it by header.stamp and interpolated.
    fs: 500.0
    # Relative L2 truncation error allowed for each impulse response (sets the FIR length).
    ir_tolerance: 1.0e-4
    # Convolution block, samples: the direct-form head per row and the FFT partition; no
    # latency (every row is predicted as it completes); larger = fewer FFT steps, a longer
    # dot product per row (README "Latency, CPU and start-up").
    block: 32
    # 'row': publish every prediction as its row completes (a controller: ~1 ms stamp to
    # output); 'block': a block's rows together when the block completes (a monitor: less
    # CPU, up to block/fs s later). The same messages either way.
    publish: row
    # Longest wait for all inputs before an input counts as silent, s.
    max_latency_s: 0.25
    # Longest input gap bridged by linear interpolation, s; longer gaps reset the stream.
    max_gap_s: 0.05
    # Silent input: 'stop' (publish nothing, ERROR diagnostic naming the topic),
    # 'hold' (hold its last value) or 'zero' (treat as zero).
    on_silent: stop
    # Daily exposure duration for the projected A(8) and VDV(8), s (8 h).
    exposure_s: 28800.0
    # DC blocker on every input (gravity, bias, static loads): averaging length, s; 0 = off.
    dc_window_s: 10.0
    # Period of /diagnostics and seat/exposure, s.
    diagnostics_period: 1.0
    frame_id: seat
    # An input never heard is STALE ("waiting for the first message"); it becomes an ERROR
    # once this start-up grace has passed while another input arrives, s.
    startup_grace_s: 5.0
    # An input without messages for this long is an ERROR even when every input is quiet,
    # s; 0 = never (an input never heard, or all inputs stopped together, stays STALE).
    input_timeout_s: 0.0
    # 1-sigma of each predicted axis, m/s^2 (z vertical, x fore-aft; an output's own std:
    # in the model config wins): its variance is published in linear_acceleration_covariance;
    # y (lateral), not predicted by the pitch-plane model, gets (1000 m/s^2)^2.
    prediction_std: 0.1
    # Add standard gravity to the published z, never x (REP 145: an upright IMU at rest
    # reads +9.81); false: the dynamic acceleration alone (README "What the prediction
    # message says").
    include_gravity: true
