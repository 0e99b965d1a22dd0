# ROS 2 parameters file for the transmissibility_analyzer node:
#   ros2 run vibtx_ros transmissibility_analyzer --ros-args \
#       --params-file config/transmissibility_analyzer.yaml -p bag_path:=/data/run1
# Every parameter is read at start-up (read-only afterwards); an unknown choice or an
# out-of-range value stops the node with exit code 2 and a message naming the parameter.
# The analysis settings are the `vibtx analyze` options of the same names (segment_s is
# --segment-s ...): with equal values the node's report.json equals the CLI's. Every
# parameter is generated from vibtx_ros.analysis.live.NODE_SETTINGS; the names used before
# issue 12 are still taken for one release, with a warning:
# aliases (before issue 12): segment_length, sample_rate, max_gap, exposure_time, window,
# max_rate; (before issue 25) max_input_rate_hz, now window_rate_hz.
# Keyed `/**/transmissibility_analyzer`: the file applies in any namespace.
#
# Published (transient local, reliable, depth 1: late subscribers get the last one):
#   transmissibility/summary    diagnostic_msgs/DiagnosticArray: status
#       'transmissibility_analyzer: summary' (counts, time-domain errors, exposure) and
#       one status 'transmissibility_analyzer: <channel>' per input channel (FRAC,
#       peaks, per 1/3-octave band mag_error_db / coherence / flagged).
#   transmissibility/<channel>  std_msgs/Float64MultiArray, row-major (5, n_freq):
#       rows f_hz, |H| measured, |H| predicted (same estimator on the predicted seat),
#       |H| model, coherence; dim[0].label names the rows, dim[1] is 'frequency'.
#       <channel> = channel name with non-alphanumerics as '_' (front_wheel,
#       hitch_wrench_force_z, ...).
#   transmissibility/parameters diagnostic_msgs/DiagnosticArray (live mode): the physical
#       parameters re-estimated over the window (as `vibtx update`): status
#       'transmissibility_analyzer: parameters' (explanation, changed, departing) and one
#       'transmissibility_analyzer: parameter <name>' per candidate (model, estimate, ratio,
#       ci95_low, ci95_high, identifiable, reason); WARN when one departs (parameter_warn).
/**/transmissibility_analyzer:
  ros__parameters:
    # Coupled model (file in the package config/ or a path); its inputs/output blocks
    # name the topics and fields to read. rear_mounted.yaml: the hydraulic lift the README
    # recommends ("Lift hydraulics"), as seat_predictor.yaml.
    model_config: rear_mounted.yaml
    # Bag mode: bag to analyse (folder or .mcap/.db3 file). The node writes the report,
    # publishes the summary, lingers, and exits 0 (2 when the bag is bad or truncated:
    # a truncated bag still gets a partial report). '' = live mode (below).
    bag_path: ''
    # Bag mode: report folder (report.json, frf_<channel>.csv, seat_psd.csv, PNGs).
    output_dir: vibtx_report
    # Bag mode: also write the PNGs (`vibtx analyze --no-plots`: false).
    plots: true
    # Welch segment length, s (0.5-600): resolution 1/segment_s Hz (16 s -> 0.0625 Hz).
    # Shortened automatically (with a warning) when the record is too short for 8 averages.
    segment_s: 16.0
    # Segment overlap fraction (0-0.9; Hann window: 0.5-0.67).
    overlap: 0.5
    # Analysis grid rate, Hz; 0.0 = the nominal rate of the measured seat topic.
    fs: 0.0
    # Longest stamp gap bridged by interpolation, s (0-10); longer gaps are never bridged.
    max_gap_s: 0.05
    # A 1/3-octave band is flagged when |magnitude error| > error_db dB (0.01-40) and its
    # coherence > coherence_min (0-0.999).
    error_db: 1.5
    coherence_min: 0.9
    # 'auto': the recorded seat/accel_predicted when present, else predict offline;
    # 'recorded' or 'offline'.
    prediction: auto
    # Daily exposure duration for A(8) and VDV(8), s (1-86400).
    exposure_s: 28800.0
    # Bag mode: stay up this long after publishing the summary, s (0-3600).
    linger: 2.0
    # Live mode: estimate period, s (0.1-3600); without new samples the last estimate is
    # republished.
    update_period: 5.0
    # Live mode: analysed history, s of stamp time (1-7200).
    window_s: 300.0
    # Live mode: highest input rate kept over the whole window, Hz (1-100000): each topic
    # has a ring buffer of window_s * window_rate_hz rows (bounded memory; the oldest
    # rows are overwritten beyond it and counted as '<topic>.overwritten' in the summary).
    window_rate_hz: 1000.0
    # Live mode: re-estimate the physical parameters over the window at most every
    # parameters_period s (0 = never; a fit takes seconds) and publish them.
    parameters_period: 60.0
    # Live mode: WARN when a parameter departs from the model by more than this fraction
    # with its 95 % interval excluding the model value (0-10).
    parameter_warn: 0.1
    # Live mode subscriptions: 'sensor_data' (best effort, REP 2003) or 'reliable'
    # (lossless from reliable publishers such as `ros2 bag play`; 4096-deep queue).
    input_qos: sensor_data
