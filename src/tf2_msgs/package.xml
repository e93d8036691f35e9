<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.2.0</version>
  <description>tf2_msgs' message interface (TFMessage, TF2Error) built by wmr from its upstream definitions, for environments without tf2_msgs (the PyPI ROS 2 wheels have none). Same package, type and field names as ros2/geometry2's tf2_msgs, hence the same RIHS01 type hashes. `make build` skips it when the underlay provides tf2_msgs.</description>
  <maintainer email="maintainers@users.noreply.wmr.example">Wmr maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
