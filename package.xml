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
  <maintainer email="vibtx@example.com">vibtx_ros developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-threadpoolctl</exec_depend>
  <!-- rosbags and mcap (Foxglove) have no rosdep keys: pip installs them (setup.py) -->

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
