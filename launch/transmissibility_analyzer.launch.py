# SPDX-License-Identifier: Apache-2.0
"""
Launch the transmissibility_analyzer: namespace, use_sim_time, params file, model config.

    ros2 launch vibtx_ros transmissibility_analyzer.launch.py bag_path:=/data/run1
    ros2 launch vibtx_ros transmissibility_analyzer.launch.py namespace:=veh1   # live

The params file is keyed ``/**/transmissibility_analyzer`` so it applies in the
namespace; the arguments below override it. Every argument whose name is a node
parameter has that parameter's default (``test/nodes/test_launch.py`` holds them to
``vibtx_ros.analysis.live.NODE_SETTINGS``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

#: Launch arguments: name -> (default, description). ``None``: computed below.
ARGUMENTS = {
    'namespace': ('', 'Namespace of the node (one per vehicle)'),
    'use_sim_time': ('false', 'Use /clock; the node stamps its summaries with it'),
    'params_file': (None, 'Parameters file (default: the installed '
                          'config/transmissibility_analyzer.yaml)'),
    'model_config': ('rear_mounted.yaml', 'Coupled model config: a file in the package '
                                          'config/ or a path'),
    'bag_path': ('', "Bag to analyse (folder or file); '' = live mode"),
    'output_dir': ('vibtx_report', 'Report folder (bag mode)'),
}
#: String parameters (typed: an empty or numeric-looking text stays a string).
STRINGS = ('model_config', 'bag_path', 'output_dir')
#: Arguments passed to the node as parameters of the same name.
PARAMETERS = ('use_sim_time', 'model_config', 'bag_path', 'output_dir')


def generate_launch_description() -> LaunchDescription:
    """Declare the arguments and the node."""
    share = FindPackageShare('vibtx_ros')
    defaults = {'params_file': PathJoinSubstitution(
        [share, 'config', 'transmissibility_analyzer.yaml'])}
    actions = [DeclareLaunchArgument(name, default_value=defaults.get(name, default),
                                     description=text)
               for name, (default, text) in ARGUMENTS.items()]
    actions.append(Node(
        package='vibtx_ros', executable='transmissibility_analyzer',
        name='transmissibility_analyzer', namespace=LaunchConfiguration('namespace'),
        output='screen',
        parameters=[LaunchConfiguration('params_file'),
                    {name: (ParameterValue(LaunchConfiguration(name), value_type=str)
                            if name in STRINGS else LaunchConfiguration(name))
                     for name in PARAMETERS}]))
    return LaunchDescription(actions)
