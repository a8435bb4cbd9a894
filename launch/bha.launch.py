"""Bring up the BHA suite in a ROS 2 install: `ros2 launch bha_ros bha.launch.py`.

Arguments: backend:=sim|can, model:=full|paper, namespace:=bha, controller:=true|false,
record:=false|true, rviz:=false|true (rviz2 with rviz/bha.rviz, where rviz2 is installed).
Outside a ROS install, `bha bringup` starts the same processes.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, LogInfo, OpaqueFunction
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
        DeclareLaunchArgument("rviz", default_value="false", description="true: start rviz2 with rviz/bha.rviz"),
    ]
    # The simulator runs only with the sim backend; on hardware the arm is real.
    is_sim = IfCondition(PythonExpression(["'", LaunchConfiguration("backend"), "' == 'sim'"]))
    nodes = [
        Node(package="bha_ros", executable="simulator", namespace=ns, condition=is_sim,
             parameters=[PathJoinSubstitution([config, "simulator.yaml"]), {"model": LaunchConfiguration("model")}]),
        Node(package="bha_ros", executable="pressure_command", namespace=ns,
             parameters=[PathJoinSubstitution([config, "pressure_command.yaml"]),
                         {"backend": LaunchConfiguration("backend")}]),
        Node(package="bha_ros", executable="controller", namespace=ns,
             condition=IfCondition(LaunchConfiguration("controller")),
             parameters=[PathJoinSubstitution([config, "controller.yaml"])]),
        Node(package="bha_ros", executable="recorder", namespace=ns,
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[PathJoinSubstitution([config, "recorder.yaml"])]),
    ]
    return LaunchDescription(args + nodes + [OpaqueFunction(function=rviz_if_asked)])


def rviz_if_asked(context) -> list:
    """rviz2 with the shipped view when rviz:=true and rviz2 is installed; else say why not."""
    if context.launch_configurations.get("rviz", "false").lower() not in ("true", "1"):
        return []
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        get_package_share_directory("rviz2")
    except PackageNotFoundError:
        return [LogInfo(msg="rviz:=true, but rviz2 is not installed here (install ros-<distro>-rviz2); "
                            "the suite runs without it")]
    view = f"{get_package_share_directory('bha_ros')}/rviz/bha.rviz"
    return [Node(package="rviz2", executable="rviz2", arguments=["-d", view], output="screen")]
