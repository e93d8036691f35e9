<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wmr_common</name>
  <version>0.2.0</version>
  <description>The seams every wmr node shares: rclpy-free parameter specs (and the README tables generated from them), the rclpy binder that declares and validates them, one node entry point (signals, executor, exit codes), stamp and quaternion helpers, a tf buffer (rclpy-free) and its /tf listener.</description>
  <maintainer email="maintainers@users.noreply.wmr.example">Wmr maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- tf2_ros' Python module (package tf2_ros_py): wmr_common.ros_tf uses it where it imports;
       the PyPI wheels have none, and there the rclpy-free wmr_common.tf_buffer stands in -->
  <exec_depend>tf2_ros_py</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
