cmake_minimum_required(VERSION 3.22)
project(robotino_msgs)

# The three Compact BHA interfaces of the vendor's robotino_msgs (BHAReadings, SetBHAPressures,
# SetCompressorsEnabled), same package, names and fields, so that a client written for the
# vendor's driver runs against bha_ros's robotino_bridge. Where the vendor's robotino_msgs is
# installed, an overlay of this one would hide its other messages: refuse to build.
string(REPLACE ":" ";" _prefixes "$ENV{AMENT_PREFIX_PATH}")
foreach(_prefix IN LISTS _prefixes)
  if(NOT _prefix STREQUAL CMAKE_INSTALL_PREFIX
     AND EXISTS "${_prefix}/share/ament_index/resource_index/packages/robotino_msgs")
    message(FATAL_ERROR "robotino_msgs is already installed in ${_prefix}: use that one and leave "
                        "msg_defs/robotino_msgs out of colcon's --base-paths (see README, Workspace build)")
  endif()
endforeach()

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BHAReadings.idl"
  "msg/SetBHAPressures.msg"
  "srv/SetCompressorsEnabled.srv"
  DEPENDENCIES builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
