<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>robotino_msgs</name>
  <version>0.1.0</version>
  <description>The Compact BHA interfaces of the vendor's robotino_msgs (BHAReadings, SetBHAPressures, SetCompressorsEnabled) with the vendor's package, names and fields, for bha_ros's robotino_bridge. bha_ros builds it only where no robotino_msgs is installed; the vendor's own package always wins.</description>
  <maintainer email="bha-ros@example.org">bha_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
