"""Bring up the BHA suite in a ROS 2 install: `ros2 launch bha_ros bha.launch.py`.

Arguments: backend:=sim|can, model:=full|paper, namespace:=bha, controller:=true|false,
record:=false|true. Outside a ROS install, `bha bringup` starts the same processes.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare


def generate_launch_description() -> LaunchDescription:
    ns = LaunchConfiguration("namespace")
    config = PathJoinSubstitution([FindPackageShare("bha_ros"), "config"])
    args = [
        DeclareLaunchArgument("backend", default_value="sim", description="sim | can"),
        DeclareLaunchArgument("model", default_value="full", description="full | paper"),
        DeclareLaunchArgument("namespace", default_value="bha"),
        DeclareLaunchArgument("controller", default_value="true"),
        DeclareLaunchArgument("record", default_value="false"),
    ]
    # The simulator runs only with the sim backend; on hardware the arm is real.
    is_sim = IfCondition(PythonExpression(["'", LaunchConfiguration("backend"), "' == 'sim'"]))
    nodes = [
        Node(package="bha_ros", executable="simulator", namespace=ns, condition=is_sim,
             parameters=[PathJoinSubstitution([config, "simulator.yaml"]), {"model": LaunchConfiguration("model")}]),
        Node(package="bha_ros", executable="pressure_command", namespace=ns,
             parameters=[PathJoinSubstitution([config, "pressure_command.yaml"]),
                         {"backend": LaunchConfiguration("backend")}]),
        # The controller closes the loop on the estimate: pots plus the terminal-like read-back
        # in simulation, plus the gateway's CAN read-back on hardware.
        Node(package="bha_ros", executable="estimator", namespace=ns,
             condition=IfCondition(LaunchConfiguration("controller")),
             parameters=[PathJoinSubstitution([config, "estimator.yaml"]),
                         {"pressure_topic": PythonExpression(["'pressure_readback' if '", LaunchConfiguration("backend"),
                                                              "' == 'sim' else 'pressure'"])}]),
        Node(package="bha_ros", executable="controller", namespace=ns,
             condition=IfCondition(LaunchConfiguration("controller")),
             parameters=[PathJoinSubstitution([config, "controller.yaml"])]),
        Node(package="bha_ros", executable="recorder", namespace=ns,
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[PathJoinSubstitution([config, "recorder.yaml"])]),
    ]
    return LaunchDescription(args + nodes)
