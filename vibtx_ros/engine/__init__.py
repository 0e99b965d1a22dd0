# SPDX-License-Identifier: Apache-2.0
"""
The streaming engines the nodes run, ROS-free.

:mod:`~vibtx_ros.engine.predictor` (stamped inputs in, predicted seat acceleration out),
its settings table :mod:`~vibtx_ros.engine.predictor_settings`, the published prediction
message :mod:`~vibtx_ros.engine.rep145`, and
:mod:`~vibtx_ros.engine.health` (what is true now, per input and for the prediction).
They import the core (dynamics, signal, bagio) and the foundation, never jobs, commands,
nodes or rclpy; the nodes, jobs and analysis import them.
"""
