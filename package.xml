<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vibtx_ros</name>
  <version>0.1.0</version>
  <description>
    Vibration transmission from tractor wheels and implements to the operator seat:
    substructured tractor + linkage models (Craig-Bampton, primal and frequency-based
    coupling), a real-time seat-acceleration predictor node and a measured-versus-predicted
    transmissibility analyzer for recorded bags.
  </description>
  <!-- Placeholder contact: the repository names no maintainer address; replace it with the
       team's real one before a release (README "Install with rosdep"). Not an example.com
       address: .invalid (RFC 2606) cannot be mistaken for a working mailbox. -->
  <maintainer email="maintainers@vibtx-ros.invalid">vibtx_ros maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key below is a released ROS 2 Jazzy package or a key of ros/rosdistro
       rosdep/python.yaml; test/foundation/test_rosdep_keys.py checks them against the
       vendored snapshot test/foundation/rosdep_keys.yaml (source and date inside). -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- No rosdep key in the snapshot (pip installs them, README's pip line and setup.py):
       rosbags (python3-rosbags-pip is not a key there), mcap, lz4, zstandard, pyuff,
       isal (optional: faster chunk CRCs), threadpoolctl (python3-threadpoolctl not verified in the snapshot). -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <!-- Test tools without a verified key (pip, setup.py extra `test`): ruff, dask[distributed],
       mcap-ros2-support, colcon's PyPI packages. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
