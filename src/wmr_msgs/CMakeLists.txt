cmake_minimum_required(VERSION 3.8)
project(wmr_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(nav_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/WheelSpeeds.msg"
  "msg/ControllerState.msg"
  "msg/Contact.msg"
  "msg/ReplanEvent.msg"
  "srv/PlanPath.srv"
  "action/NavigateToPose.action"
  DEPENDENCIES builtin_interfaces std_msgs geometry_msgs nav_msgs action_msgs
)

# The PyPI ROS 2 wheels export *__rosidl_generator_py targets whose
# INTERFACE_INCLUDE_DIRECTORIES name the wheel builder's Python headers
# (/opt/python/cp311-cp311/include/python3.11), which do not exist here and
# make CMake's generate step fail. Keep only include directories that exist.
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
