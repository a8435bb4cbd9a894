cmake_minimum_required(VERSION 3.22)
project(tf2_msgs)

# This package holds only TFMessage. Where a real tf2_msgs is installed (a ROS install), an
# overlay of this one would hide its services and actions from tf2_ros: refuse to build.
string(REPLACE ":" ";" _prefixes "$ENV{AMENT_PREFIX_PATH}")
foreach(_prefix IN LISTS _prefixes)
  if(NOT _prefix STREQUAL CMAKE_INSTALL_PREFIX
     AND EXISTS "${_prefix}/share/ament_index/resource_index/packages/tf2_msgs")
    message(FATAL_ERROR "tf2_msgs is already installed in ${_prefix}: use that one and leave "
                        "msg_defs/tf2_msgs out of colcon's --base-paths (see README, Workspace build)")
  endif()
endforeach()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
