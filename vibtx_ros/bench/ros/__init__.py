# SPDX-License-Identifier: Apache-2.0
"""
The node benchmark's ROS processes: load probe, echo node, seat_predictor variants.

Started by :mod:`vibtx_ros.bench.node` as ``python -m vibtx_ros.bench.ros.<name>`` (never
installed as product scripts); the only rclpy code outside :mod:`vibtx_ros.nodes`.
"""
