# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros: vibration transmission from tractor wheels and implements to the seat.

The package is split into a ROS-free core (:mod:`vibtx_ros.dynamics`,
:mod:`vibtx_ros.signal`, :mod:`vibtx_ros.bagio`) and thin ROS 2 nodes in
:mod:`vibtx_ros.nodes`. Importing this package never imports rclpy.
"""

__all__ = ['__version__']

__version__ = '0.1.0'
