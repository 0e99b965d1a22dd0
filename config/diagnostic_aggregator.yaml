# diagnostic_aggregator analyzers for vibtx_ros (the aggregator node is called `analyzers`,
# as in diagnostic_aggregator's own example_analyzers.yaml, ros/diagnostics):
#   ros2 run diagnostic_aggregator aggregator_node --ros-args \
#     --params-file $(ros2 pkg prefix vibtx_ros)/share/vibtx_ros/config/diagnostic_aggregator.yaml
# Every seat_predictor status is named '<node's fully qualified name>: <what>':
#   /veh1/seat_predictor: stream
#   /veh1/seat_predictor: input front_wheel (/veh1/front_wheel/accel)
#   /veh1/seat_predictor: ISO 2631-1 exposure (predicted seat)
# so one analyzer groups them all, whatever the namespace (one vehicle per namespace);
# the aggregator keeps the full names, so two vehicles never share an item. An input not
# heard yet is STALE (no data), not ERROR; `timeout` marks an item STALE when its node
# stops publishing. (The transmissibility_analyzer publishes its summary on
# transmissibility/summary, not on /diagnostics: nothing to aggregate here.)
/**/analyzers:
  ros__parameters:
    path: Vehicles
    seat_predictor:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Seat vibration
      contains: ['seat_predictor: ']
      timeout: 5.0
