# SPDX-License-Identifier: Apache-2.0
"""
Launch the seat_predictor: namespace, use_sim_time, params file, model config.

    ros2 launch vibtx_ros seat_predictor.launch.py namespace:=veh1 model_config:=tractor.yaml
    ros2 launch vibtx_ros seat_predictor.launch.py managed:=true   # the lifecycle variant

``managed:=true`` starts ``seat_predictor_lifecycle`` (unconfigured, for a lifecycle
manager such as Nav2's ``lifecycle_manager`` with ``node_names: [<namespace>/seat_predictor]``);
otherwise the plain node, which configures and activates itself. The params file is
keyed ``/**/seat_predictor`` so it applies in the namespace; ``model_config`` and the
other arguments below override it. Every argument whose name is a node parameter has
that parameter's default (``test/nodes/test_launch.py`` holds them to
``vibtx_ros.engine.predictor.NODE_SETTINGS``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition, UnlessCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

#: Launch arguments: name -> (default, description). ``None``: computed below.
ARGUMENTS = {
    'namespace': ('', 'Namespace of the node (one per vehicle: veh1, veh2 ...)'),
    'use_sim_time': ('false', 'Use /clock (ros2 bag play --clock); the health timers run '
                              'on the steady clock either way'),
    'params_file': (None, 'Parameters file (default: the installed '
                          'config/seat_predictor.yaml)'),
    'model_config': ('rear_mounted.yaml', 'Coupled model config: a file in the package '
                                          'config/ or a path'),
    'input_qos': ('sensor_data', "'sensor_data' (receives from every publisher) or "
                                 "'reliable'"),
    'managed': ('false', 'Start the lifecycle variant (seat_predictor_lifecycle)'),
}
#: String parameters (typed: an empty or numeric-looking text stays a string).
STRINGS = ('model_config', 'input_qos')
#: Arguments passed to the node as parameters of the same name.
PARAMETERS = ('use_sim_time', 'model_config', 'input_qos')


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the node (plain or lifecycle)."""
    share = FindPackageShare('vibtx_ros')
    defaults = {'params_file': PathJoinSubstitution([share, 'config', 'seat_predictor.yaml'])}
    actions = [DeclareLaunchArgument(name, default_value=defaults.get(name, default),
                                     description=text)
               for name, (default, text) in ARGUMENTS.items()]
    overrides = {name: (ParameterValue(LaunchConfiguration(name), value_type=str)
                        if name in STRINGS else LaunchConfiguration(name))
                 for name in PARAMETERS}
    for executable, condition in (('seat_predictor', UnlessCondition),
                                  ('seat_predictor_lifecycle', IfCondition)):
        actions.append(Node(
            package='vibtx_ros', executable=executable, name='seat_predictor',
            namespace=LaunchConfiguration('namespace'), output='screen',
            parameters=[LaunchConfiguration('params_file'), overrides],
            condition=condition(LaunchConfiguration('managed'))))
    return LaunchDescription(actions)
