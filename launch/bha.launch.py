"""Bring up the BHA suite in a ROS 2 install: `ros2 launch bha_ros bha.launch.py`.

The nodes, their parameters and their order come from bha_ros.suite's table, the one `bha
bringup` (outside a ROS install) and `bha demo` start from: the launch arguments are that
table's options (see ARGUMENTS below, or `ros2 launch bha_ros bha.launch.py --show-args`).
On the CAN backend the gateway's independent watchdog (gateway_watchdog) runs beside it and
vents the terminal when the gateway's heartbeat stops; if the watchdog cannot report a
complete vent, `bha can failsafe-vent` tries once more, and the launch ends with a non-zero
status. Every node stops (the gateway vents) if this launch process is killed.
"""
import time

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from bha_ros.processes import find_executable
from bha_ros.share import share_file
from bha_ros.suite import Role, SuiteOptions, suite_table
from bha_ros.supervision.deadman import EXIT_CLEAN, EXIT_VENTED
from bha_ros.supervision.heartbeat import free_udp_port
from bha_ros.supervision.supervisor import supervisor_environment

CAN_ARGS = ("can_config", "interface", "channel")  # pressure_command parameters, empty = can.yaml's
# name -> (default, description); every one is a SuiteOptions field but rviz.
ARGUMENTS = {
    "backend": ("sim", "where commands go: sim (the simulator is the arm) or can (the valve terminal over CAN)"),
    "model": ("full", "simulator model: full, or paper (the seed's; no controller then: it does not bend)"),
    "namespace": ("bha", "ROS namespace of every node"),
    "controller": ("true", "start the estimator and the tip controller (true | false)"),
    "record": ("false", "record every topic under the namespace: true (to bha_<date>_<time> in the working "
                        "directory, as the recorder names it), false, or a bag folder"),
    "feedback": ("estimate", "the controller's measured tip: estimate (string pots), truth (the simulator's "
                             "tip_pose) or a PoseStamped topic (motion capture)"),
    "can_config": ("", "backend can: CAN settings YAML; empty = the installed config/can.yaml"),
    "interface": ("", "backend can: python-can interface (socketcan, pcan, ...); empty = from can_config"),
    "channel": ("", "backend can: python-can channel (can0, PCAN_USBBUS1, ...); empty = from can_config"),
    "view": ("false", "also start the viewer: a Foxglove WebSocket server on ws://127.0.0.1:8765 (true | false; "
                      "no RViz needed)"),
    "robotino_bridge": ("false", "also start the robotino_bridge, the vendor's robotino_msgs interface on "
                                 "/bha_readings, /set_bha_pressures, /set_compressor_enabled (true | false)"),
    "policy": ("", "a policy file (.npz, bha_ros.learn.policy) the controller runs as its control law instead of "
                   "the tip controller; empty = the tip controller"),
    "rviz": ("false", "true: start rviz2 with rviz/bha.rviz, where rviz2 is installed"),
}


def _true(text: str) -> bool:
    if text.lower() not in ("true", "false", "1", "0"):
        raise ValueError(f"launch argument {text!r}: use true or false")
    return text.lower() in ("true", "1")


def _bag(record: str) -> str:
    """record:= as the table's bag folder ("" = no recorder)."""
    if record.lower() in ("true", "false", "1", "0", ""):
        return time.strftime("bha_%Y%m%d_%H%M%S") if record and _true(record) else ""
    return record


def suite_options(context) -> SuiteOptions:
    """The launch arguments as the suite's options (checked as `bha bringup` checks them)."""
    arg = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    return SuiteOptions(backend=arg["backend"], model=arg["model"], namespace=arg["namespace"],
                        controller=_true(arg["controller"]), record=_bag(arg["record"]), feedback=arg["feedback"],
                        view=_true(arg["view"]), robotino_bridge=_true(arg["robotino_bridge"]), policy=arg["policy"],
                        watchdog_port=free_udp_port() if arg["backend"] == "can" else 0,
                        **{name: arg[name] for name in CAN_ARGS})


def suite_actions(context) -> list:
    """One action per row of the suite's table (the nodes, the watchdog), and what follows
    the watchdog's exit."""
    options = suite_options(context)
    actions: list = []
    for spec in suite_table(options):
        if not spec.ros:  # the watchdog: a plain process
            process = ExecuteProcess(cmd=[str(find_executable(spec.executable)), *spec.options()], output="screen",
                                     name=spec.executable)
            actions.append(process)
            if spec.role is Role.WATCHDOG:
                actions.append(RegisterEventHandler(OnProcessExit(target_action=process,
                                                                  on_exit=_failsafe_after_watchdog)))
            continue
        actions.append(Node(package="bha_ros", executable=spec.executable, namespace=options.namespace,
                            output="screen", parameters=[str(share_file(spec.params_file)), dict(spec.parameters)],
                            additional_env=supervisor_environment()))
    return actions


def _failsafe_after_watchdog(event, context):
    """The gateway's watchdog ended: after the gateway's clean goodbye nothing is left to do;
    after its vent the launch fails (the gateway died); else vent from here once more."""
    if event.returncode == EXIT_CLEAN:
        return None
    if event.returncode == EXIT_VENTED:
        return [LogInfo(msg="the gateway died and its watchdog vented the terminal"),
                OpaqueFunction(function=_fail(f"gateway_watchdog vented the terminal (status {event.returncode})"))]
    cmd = [str(find_executable("bha")), "can", "failsafe-vent"]
    for name in CAN_ARGS:
        value = LaunchConfiguration(name).perform(context)
        if value:
            cmd += [f"--{name.replace('_', '-')}", value]

    vent = ExecuteProcess(cmd=cmd, output="screen", name="failsafe_vent")
    fail = _fail(f"gateway_watchdog exited with status {event.returncode} without a complete vent; failsafe "
                 "vent attempted (see its line above)")
    return [LogInfo(msg=f"gateway_watchdog exited with status {event.returncode}: failsafe vent of the "
                        "valve terminal"),
            vent,
            RegisterEventHandler(OnProcessExit(target_action=vent, on_exit=[OpaqueFunction(function=fail)]))]


def _fail(message: str):
    def fail(_context):
        # An exception in an action is how a launch ends with a non-zero exit status.
        raise RuntimeError(message)

    return fail


def generate_launch_description() -> LaunchDescription:
    args = [DeclareLaunchArgument(name, default_value=default, description=description)
            for name, (default, description) in ARGUMENTS.items()]
    return LaunchDescription(args + [OpaqueFunction(function=suite_actions), OpaqueFunction(function=rviz_if_asked)])


def rviz_if_asked(context) -> list:
    """rviz2 with the shipped view when rviz:=true and rviz2 is installed; else say why not."""
    if context.launch_configurations.get("rviz", "false").lower() not in ("true", "1"):
        return []
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        get_package_share_directory("rviz2")
    except PackageNotFoundError:
        return [LogInfo(msg="rviz:=true, but rviz2 is not installed here (install ros-<distro>-rviz2); "
                            "the suite runs without it (view:=true, or `bha view`, serves it live to the "
                            "Foxglove app instead)")]
    view = f"{get_package_share_directory('bha_ros')}/rviz/bha.rviz"
    return [Node(package="rviz2", executable="rviz2", arguments=["-d", view], output="screen")]
