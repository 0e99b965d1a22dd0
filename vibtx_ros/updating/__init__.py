# SPDX-License-Identifier: Apache-2.0
"""
What changed, and what if: parameter identification from bags and what-if replay.

ROS-free, built on the model interface (``frf_to_output``) and the config's
parameter names (:mod:`vibtx_ros.dynamics.parameters`).
"""
