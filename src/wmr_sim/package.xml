<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wmr_sim</name>
  <version>0.1.0</version>
  <description>Differential-drive robot and DC-motor simulator (thesis eq. 3.1-3.9, 3.25-3.28) as ROS 2 nodes publishing odometry on sim time, plus MCAP recording and replay.</description>
  <maintainer email="wmr@example.com">wmr developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>wmr_common</exec_depend>
  <exec_depend>wmr_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- recording and reports: mcap itself is pip-only (pinned in requirements.txt) -->
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- independent references in the simulator tests: solve_ivp, expm, forced_response -->
  <test_depend>python3-scipy</test_depend>
  <test_depend>python3-control</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
