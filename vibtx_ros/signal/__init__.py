# SPDX-License-Identifier: Apache-2.0
"""ROS-free signal processing: alignment, FIR, convolution, estimation, ISO 2631-1, profiles."""
