<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>wmr_control</name>
  <version>0.2.0</version>
  <description>Go-to-goal control of a differential-drive robot: the thesis's 15 P/PI/PID, fuzzy and hybrid laws behind one selectable controller node, and a NavigateToPose navigator over it and the planner.</description>
  <maintainer email="maintainers@users.noreply.wmr.example">Wmr maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>wmr_common</exec_depend>
  <exec_depend>wmr_msgs</exec_depend>
  <exec_depend>wmr_sim</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <!-- the navigator's plan, waypoint and footprint markers -->
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <!-- tuning and sweeps (scripts/tune.py, scripts/sweep.py): the progress bar has a key; cma and
       distributed (dask) have no rosdep key at all: pip install -r requirements.txt -->
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the PID tests compare with python-control (a pip key); the fuzzy tests with scikit-fuzzy,
       which has no rosdep key at all: pip install -r requirements-test.txt -->
  <test_depend>python-control-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
