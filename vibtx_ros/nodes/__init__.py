# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 nodes: thin rclpy wiring around the ROS-free core.

In the product, only this package imports rclpy and message packages (``vibtx play``
reaches ROS through :mod:`vibtx_ros.nodes.bag_player`); the benchmark's own ROS processes in
:mod:`vibtx_ros.bench.ros` import them too, and the product never imports those.
"""
