# diagnostic_aggregator analyzers for carbody_monitor (ros/diagnostics, ros2-jazzy: aggregator_node's node is
# named "analyzers"). Run:  ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file analyzers.yaml
# Status names are "<ns>/analysis_node: <task>" (diagnostic_updater's "node: task"), hardware_id "<ns>/<topic>";
# "contains" matches every car's namespace. For one group per car, copy a block per car with
# startswith: ['car05/analysis_node: accel/'] (robot_monitor / rqt_robot_monitor show the tree).
analyzers:
  ros__parameters:
    path: Car bodies
    accelerometers:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Accelerometers
      contains: ['analysis_node: accel/']
      timeout: 10.0
    equipment:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Underframe equipment
      contains: ['analysis_node: equipment/']
      timeout: 10.0
    speed:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Vehicle
      contains: ['analysis_node: vehicle/']
      timeout: 10.0
