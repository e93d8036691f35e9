<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wmr_sim</name>
  <version>0.2.0</version>
  <description>Differential-drive robot and DC-motor simulator (thesis eq. 3.1-3.9, 3.25-3.28) as ROS 2 nodes publishing odometry on sim time, plus MCAP recording and replay.</description>
  <maintainer email="maintainers@users.noreply.wmr.example">Wmr maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>wmr_common</exec_depend>
  <exec_depend>wmr_msgs</exec_depend>
  <!-- the LiDAR and the scenario generator use its grid, ray traversal and maps -->
  <exec_depend>wmr_planner</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- the robot's tf and tf_static; built from src/tf2_msgs where the underlay has none -->
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <!-- the LiDAR's ray casting -->
  <exec_depend>python3-numba</exec_depend>
  <!-- the scenario generator writes map images -->
  <exec_depend>python3-pil</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- bags: mcap-ros2-support is a pip key (rosdep/python.yaml); pip installs mcap with it, and
       mcap brings zstandard and lz4 (chunk compression). mcap and zstandard have no rosdep key
       of their own (python3-zstandard does not exist); the exact versions are pinned in
       requirements.txt -->
  <exec_depend>mcap-ros2-support</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- independent references in the simulator tests: solve_ivp, expm, forced_response; rosbags
       reads our bags as a second library. python-control and rosbags are pip keys
       (python3-control does not exist) -->
  <test_depend>python3-scipy</test_depend>
  <test_depend>python-control-pip</test_depend>
  <test_depend>python3-rosbags-pip</test_depend>
  <!-- exact geometry for the LiDAR, contact and scenario tests (shapely; requirements-test.txt) -->
  <test_depend>python3-shapely</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
