<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>control_msgs</name>
  <version>6.8.0</version>
  <description>Stand-in for ros-controls' control_msgs with only GripperCommand (msg and action, the definitions of control_msgs 6.8.0 unchanged), for set-ups without a ROS install. bha_ros builds it only where no control_msgs is installed; a ROS install's own control_msgs always wins.</description>
  <maintainer email="bha-ros@example.org">bha_ros developers</maintainer>
  <!-- The definitions are ros2_control's: Copyright 2025 ros2_control Development Team, BSD-3-Clause (LICENSE). -->
  <license>BSD-3-Clause</license>
  <url type="repository">https://github.com/ros-controls/control_msgs</url>
  <author email="sglaser@willowgarage.com">Stuart Glaser</author>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
