cmake_minimum_required(VERSION 3.22)
project(control_msgs)

# This package holds only GripperCommand (the message and the action), taken unchanged from
# ros-controls/control_msgs 6.8.0 (BSD-3-Clause, see LICENSE). Where a real control_msgs is
# installed (a ROS install), an overlay of this one would hide its other messages and actions
# from ros2_control: refuse to build.
string(REPLACE ":" ";" _prefixes "$ENV{AMENT_PREFIX_PATH}")
foreach(_prefix IN LISTS _prefixes)
  if(NOT _prefix STREQUAL CMAKE_INSTALL_PREFIX
     AND EXISTS "${_prefix}/share/ament_index/resource_index/packages/control_msgs")
    message(FATAL_ERROR "control_msgs is already installed in ${_prefix}: use that one and leave "
                        "msg_defs/control_msgs out of colcon's --base-paths (see README, Workspace build)")
  endif()
endforeach()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GripperCommand.msg"
  "action/GripperCommand.action"
  DEPENDENCIES action_msgs
)

install(FILES LICENSE DESTINATION share/${PROJECT_NAME})
ament_export_dependencies(rosidl_default_runtime)
ament_package()
