<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.1.0</version>
  <description>Stand-in for ROS's tf2_msgs with only TFMessage (the /tf and /tf_static type), for set-ups without a ROS install. bha_ros builds it only where no tf2_msgs is installed; a ROS install's own tf2_msgs always wins.</description>
  <maintainer email="bha-ros@example.org">bha_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
