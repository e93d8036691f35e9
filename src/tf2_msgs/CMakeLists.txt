cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# The messages of tf2_msgs (ros2/geometry2, Jazzy), for an underlay without that package (the
# PyPI wheels). Same names and fields as upstream, so rosidl computes the same RIHS01 hashes and
# viewers on a full ROS install read our /tf. The Makefile skips this package when the underlay
# has tf2_msgs. Upstream's FrameGraph service and LookupTransform action (tf2_ros' buffer server)
# are not built: nothing here serves them.

# A real tf2_msgs in the underlay must not be shadowed by this one (its tf2_ros and RViz load
# tf2_msgs' libraries from the first prefix that has them, and these lack the service and action):
# refuse to build when a prefix on AMENT_PREFIX_PATH other than this package's own install has
# tf2_msgs in its ament index (scripts/underlay_skips.sh applies the same rule for make build).
string(REPLACE ":" ";" _wmr_prefixes "$ENV{AMENT_PREFIX_PATH}")
get_filename_component(_wmr_own "${CMAKE_INSTALL_PREFIX}" REALPATH)
foreach(_wmr_prefix IN LISTS _wmr_prefixes)
  get_filename_component(_wmr_real "${_wmr_prefix}" REALPATH)
  if(NOT _wmr_real STREQUAL _wmr_own AND
     EXISTS "${_wmr_prefix}/share/ament_index/resource_index/packages/tf2_msgs")
    message(FATAL_ERROR "tf2_msgs is already installed in ${_wmr_prefix}: use it and skip "
      "this stand-in, `colcon build --packages-skip tf2_msgs` (make build does so itself)")
  endif()
endforeach()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  "msg/TF2Error.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

# The PyPI ROS 2 wheels' exported include directories name the wheel builder's Python headers,
# which do not exist here (see src/wmr_msgs/CMakeLists.txt): keep only directories that exist.
get_directory_property(_wmr_imported_targets IMPORTED_TARGETS)
foreach(_target IN LISTS _wmr_imported_targets)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_existing "")
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _existing "${_dir}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_existing}")
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
