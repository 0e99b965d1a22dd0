# Vendored snapshot of the rosdep keys package.xml may use (issue 28: "rosdep that installs").
# Source: https://github.com/ros/rosdistro rosdep/python.yaml at commit
#   000730dc5f916eb05b15d3f183bd1c17bf1b4722, read 2026-12-24 (each entry below copied as the
#   key name and its ubuntu/debian package). ROS packages resolve through the Jazzy
#   distribution file (jazzy/distribution.yaml), not base.yaml: the ones we use are listed
#   with the repository that releases them.
# `absent` lists the names the issue found in, or proposed for, package.xml that are NOT keys
# in that snapshot (checked at the place the sorted file would hold them).
source: ros/rosdistro rosdep/python.yaml @ 000730dc5f916eb05b15d3f183bd1c17bf1b4722
date: 2026-12-24
python:
  python3-numpy: python3-numpy
  python3-scipy: python3-scipy
  python3-yaml: python3-yaml
  python3-matplotlib: python3-matplotlib
  python3-pytest: python3-pytest
  python3-pytest-timeout: python3-pytest-timeout
  python3-hypothesis: python3-hypothesis
ros_jazzy:
  rclpy: ros2/rclpy
  rcl_interfaces: ros2/rcl_interfaces
  lifecycle_msgs: ros2/rcl_interfaces
  rosgraph_msgs: ros2/rcl_interfaces
  std_msgs: ros2/common_interfaces
  sensor_msgs: ros2/common_interfaces
  geometry_msgs: ros2/common_interfaces
  diagnostic_msgs: ros2/common_interfaces
  ament_index_python: ament/ament_index
absent:
  - python3-lz4
  - python3-zstandard
  - python3-rosbags-pip
  - python3-mcap
