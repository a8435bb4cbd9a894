cmake_minimum_required(VERSION 3.22)
project(bha_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/BellowsPressures.msg"
  "msg/ArmState.msg"
  "msg/StringPotReadings.msg"
  "msg/BoardSensors.msg"
  "msg/SetpointStatus.msg"
  "action/MoveTip.action"
  "action/Rotate.action"
  DEPENDENCIES std_msgs geometry_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
