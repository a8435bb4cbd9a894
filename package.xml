<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>bha_ros</name>
  <version>0.1.0</version>
  <description>Simulator, pressure gateway (simulation or CAN valve terminal), tip controller and bag tools for the Festo Bionic Handling Assistant trunk of the Robotino XT.</description>
  <maintainer email="bha-ros@example.org">bha_ros developers</maintainer>
  <license>Apache-2.0</license>

  <!-- Every key is a rosdep key. Keys ending in -pip that rosdistro lacks (mcap, mcap-ros2-support, lz4, zstandard)
       are defined in rosdep/bha_ros.yaml: see the README's "ROS 2 workspace build". -->
  <buildtool_depend>python3-setuptools</buildtool_depend>

  <!-- ROS packages -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>bha_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>action_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <!-- the gripper action (control_msgs/action/GripperCommand) and the vendor's interface (robotino_bridge) -->
  <exec_depend>control_msgs</exec_depend>
  <exec_depend>robotino_msgs</exec_depend>
  <!-- tf2_ros: targets in frames other than the arm's base (without it they are refused) -->
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <!-- Python libraries -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-can</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- progress bars of long commands (bha_ros/progress.py) -->
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-lz4-pip</exec_depend>
  <exec_depend>python3-zstandard-pip</exec_depend>
  <!-- the live viewer (bha view): Foxglove WebSocket server; its protocol client decodes with mcap_ros2 -->
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>
  <exec_depend>python3-websockets-pip</exec_depend>
  <exec_depend>python3-gymnasium-pip</exec_depend>
  <exec_depend>python3-mcap-ros2-support-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
