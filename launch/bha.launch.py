"""Bring up the BHA suite in a ROS 2 install: `ros2 launch bha_ros bha.launch.py`.

Arguments: backend:=sim|can, model:=full|paper, namespace:=bha, controller:=true|false,
record:=false|true, rviz:=false|true (rviz2 with rviz/bha.rviz, where rviz2 is installed),
feedback:=estimate|truth|<PoseStamped topic> (the controller's measured tip:
the estimator's tip_estimate, the simulator's tip_pose, or e.g. motion capture), tip_pose:=<the
topic `truth` reads>, can_config:=, interface:=, channel:= (CAN backend: which terminal).
The estimator starts with the controller.
With model:=paper the controller is not started (the paper model does not bend with pressure).
On the CAN backend, if pressure_command exits abnormally, `bha can failsafe-vent` vents the
terminal and stops its closed loop, and the launch ends with a non-zero status.
Outside a ROS install, `bha bringup` starts the same processes with the same supervision.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.conditions import IfCondition
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration, PathJoinSubstitution, PythonExpression
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

from bha_ros.bringup import find_executable

CAN_ARGS = ("can_config", "interface", "channel")  # pressure_command parameters, empty = can.yaml's


def _failsafe_on_gateway_exit(event, context):
    """pressure_command ended: on the CAN backend with a non-zero status, vent from here."""
    if event.returncode == 0 or LaunchConfiguration("backend").perform(context) != "can":
        return None
    cmd = [str(find_executable("bha")), "can", "failsafe-vent"]
    for name in CAN_ARGS:
        value = LaunchConfiguration(name).perform(context)
        if value:
            cmd += [f"--{name.replace('_', '-')}", value]

    def fail(_context):
        # An exception in an action is how a launch ends with a non-zero exit status.
        raise RuntimeError(f"pressure_command exited with status {event.returncode} on the CAN "
                           "backend; failsafe vent attempted (see its line above)")

    vent = ExecuteProcess(cmd=cmd, output="screen", name="failsafe_vent")
    return [LogInfo(msg=f"pressure_command exited with status {event.returncode}: failsafe vent of the "
                        "valve terminal"),
            vent,
            RegisterEventHandler(OnProcessExit(target_action=vent, on_exit=[OpaqueFunction(function=fail)]))]


def generate_launch_description() -> LaunchDescription:
    ns = LaunchConfiguration("namespace")
    config = PathJoinSubstitution([FindPackageShare("bha_ros"), "config"])
    args = [
        DeclareLaunchArgument("backend", default_value="sim", description="sim | can"),
        DeclareLaunchArgument("model", default_value="full", description="full | paper"),
        DeclareLaunchArgument("namespace", default_value="bha"),
        DeclareLaunchArgument("controller", default_value="true"),
        DeclareLaunchArgument("record", default_value="false"),
        DeclareLaunchArgument("feedback", default_value="estimate",
                              description="estimate | truth | a PoseStamped topic (motion capture)"),
        DeclareLaunchArgument("rviz", default_value="false", description="true: start rviz2 with rviz/bha.rviz"),
        DeclareLaunchArgument("tip_pose", default_value="tip_pose",
                              description="measured tip topic for the controller (e.g. motion capture)"),
        *[DeclareLaunchArgument(name, default_value="") for name in CAN_ARGS],
    ]
    backend = LaunchConfiguration("backend")
    # The simulator runs only with the sim backend; on hardware the arm is real.
    is_sim = IfCondition(PythonExpression(["'", backend, "' == 'sim'"]))
    run_controller = IfCondition(PythonExpression(
        ["'", LaunchConfiguration("controller"), "'.lower() == 'true' and not ('", backend,
         "' == 'sim' and '", LaunchConfiguration("model"), "' == 'paper')"]))
    gateway_params = {"backend": backend, **{name: ParameterValue(LaunchConfiguration(name), value_type=str)
                                             for name in CAN_ARGS}}
    gateway = Node(package="bha_ros", executable="pressure_command", namespace=ns,
                   parameters=[PathJoinSubstitution([config, "pressure_command.yaml"]), gateway_params])
    nodes = [
        Node(package="bha_ros", executable="simulator", namespace=ns, condition=is_sim,
             parameters=[PathJoinSubstitution([config, "simulator.yaml"]), {"model": LaunchConfiguration("model")}]),
        gateway,
        # The estimator: pots plus the terminal-like read-back in simulation, plus the
        # gateway's CAN read-back on hardware.
        Node(package="bha_ros", executable="estimator", namespace=ns, condition=run_controller,
             parameters=[PathJoinSubstitution([config, "estimator.yaml"]),
                         {"pressure_topic": PythonExpression(["'pressure_readback' if '", backend,
                                                              "' == 'sim' else 'pressure'"])}]),
        Node(package="bha_ros", executable="controller", namespace=ns, condition=run_controller,
             remappings=[("tip_pose", LaunchConfiguration("tip_pose"))],
             parameters=[PathJoinSubstitution([config, "controller.yaml"]),
                         {"feedback": LaunchConfiguration("feedback")}]),
        Node(package="bha_ros", executable="recorder", namespace=ns,
             condition=IfCondition(LaunchConfiguration("record")),
             parameters=[PathJoinSubstitution([config, "recorder.yaml"])]),
        RegisterEventHandler(OnProcessExit(target_action=gateway, on_exit=_failsafe_on_gateway_exit)),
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
