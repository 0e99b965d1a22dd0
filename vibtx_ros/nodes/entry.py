# SPDX-License-Identifier: Apache-2.0
"""
The installed executables' entry points: signals handled before the node's imports.

``ros2 run vibtx_ros seat_predictor`` runs a console script that imports its entry point's
module first. The node modules import rclpy, numpy and scipy (3-5 s on a loaded 2-core
machine), and a SIGINT/SIGTERM in that time would end the process by the default action
(killed by SIGTERM, or a ``KeyboardInterrupt`` traceback for SIGINT). These entry points
install the handlers of :mod:`vibtx_ros.interrupt` first and then import the node, so a
signal at any moment of the start is a clean stop: exit 0, nothing created. In a core-only
install (``pip install vibtx_ros`` without the ``ros`` extra) the executables exist but ROS
2 does not: they say so in one line naming what to install and exit 2 (no traceback).
"""

from __future__ import annotations

import importlib
import sys

from vibtx_ros import blas, interrupt

__all__ = ['EXIT_NO_ROS', 'ROS_PACKAGES', 'seat_predictor', 'seat_predictor_lifecycle',
           'transmissibility_analyzer']


#: Top-level packages of ROS 2 the nodes import (absent from a core-only install).
ROS_PACKAGES = ('rclpy', 'rcl_interfaces', 'std_msgs', 'sensor_msgs', 'geometry_msgs',
                'diagnostic_msgs', 'builtin_interfaces', 'rosidl_runtime_py', 'rpyutils',
                'lifecycle_msgs', 'rosgraph_msgs')
#: Exit code of a node started where ROS 2 is not installed.
EXIT_NO_ROS = 2


def _run(module: str) -> int:
    """Import ``vibtx_ros.nodes.<module>`` and run its ``main`` under the signal handlers."""
    blas.apply()  # the product's BLAS thread policy (vibtx_ros.blas), before numpy loads
    with interrupt.handle_signals():
        try:
            importlib.import_module(f'vibtx_ros.nodes.{module}').main()
        except KeyboardInterrupt:
            pass    # stopped before the node was built (or after it ended): nothing to finish
        except ModuleNotFoundError as exc:
            if (exc.name or '').split('.')[0] not in ROS_PACKAGES:
                raise
            print(f'{module}: ROS 2 is not installed here (no module {exc.name!r}): '
                  "pip install 'vibtx_ros[ros]' (the ROS 2 Jazzy wheels), or run it from a "
                  'ROS 2 Jazzy install (apt install ros-jazzy-ros-base, then source '
                  '/opt/ros/jazzy/setup.bash)', file=sys.stderr)
            return EXIT_NO_ROS
    return 0


def seat_predictor() -> int:
    """Run ``ros2 run vibtx_ros seat_predictor``."""
    return _run('seat_predictor')


def seat_predictor_lifecycle() -> int:
    """Run ``ros2 run vibtx_ros seat_predictor_lifecycle`` (a managed node)."""
    return _run('seat_predictor_lifecycle')


def transmissibility_analyzer() -> int:
    """Run ``ros2 run vibtx_ros transmissibility_analyzer``."""
    return _run('transmissibility_analyzer')
