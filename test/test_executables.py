"""What `ros2 run` and `ros2 launch` would do, checked without ros2cli and launch.

`ros2 run bha_ros X` resolves X through the ament index to <prefix>/lib/bha_ros/X; these
tests do exactly that lookup, start the file found and see the node on the graph. The
launch file is imported with recording stand-ins for the launch API (launch is not on
PyPI), and everything it names must exist in the install.
"""
from __future__ import annotations

import re
import subprocess
import types
from pathlib import Path

import pytest
from launch_stub import load_launch_file

from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.transport import CanTransport, ValveTerminalClient
from bha_ros.errors import BhaError
from bha_ros.processes import find_executable
from ros_harness import NodeProcesses, Probe, node_env, shared_can_bus
from waiting import wait_until

EXECUTABLES = ("simulator", "pressure_command", "controller", "recorder", "estimator", "viewer", "robotino_bridge")


@pytest.mark.parametrize("name", EXECUTABLES)
def test_executable_found_like_ros2_run(name):
    from ament_index_python.packages import get_package_prefix

    exe = find_executable(name)
    assert exe == Path(get_package_prefix("bha_ros")) / "lib" / "bha_ros" / name


def test_unknown_executable_is_a_clear_error():
    with pytest.raises(BhaError, match="no executable 'nope'.*found: .*simulator"):
        find_executable("nope")


@pytest.mark.ros
@pytest.mark.parametrize("name,args", [
    ("simulator", ["-p", "model:=paper"]),
    ("pressure_command", []),
    ("controller", []),
    ("estimator", []),
    ("recorder", ["-p", "output:={tmp}/bag"]),
    ("viewer", ["-p", "port:=0"]),
    ("robotino_bridge", []),
])
def test_started_executable_comes_up_on_the_graph(name, args, ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run(name, *[a.format(tmp=tmp_path) for a in args])
    probe = Probe(ros_domain_id)
    try:
        wait_until(lambda: (name, "/bha") in probe.node.get_node_names_and_namespaces(),
                   60, f"{name} on the ROS graph")
    finally:
        probe.close()
        code = nodes.stop_node(name)
    assert code == 0, nodes.log(name)


@pytest.mark.ros
@pytest.mark.parametrize("remap,expected", [(None, "/bha"), ("arm2", "/arm2")])
def test_default_namespace_is_bha_and_remappable(remap, expected, ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.run("pressure_command", namespace=remap)
    probe = Probe(ros_domain_id)
    try:
        wait_until(lambda: ("pressure_command", expected) in probe.node.get_node_names_and_namespaces(),
                   60, f"pressure_command in {expected}")
    finally:
        probe.close()
        assert nodes.stop_node("pressure_command") == 0


# --- the launch file -----------------------------------------------------------------------
LAUNCH_DEFAULTS = {"backend": "sim", "model": "full", "namespace": "bha", "controller": "true", "record": "out/bag",
                   "feedback": "estimate", "can_config": "", "interface": "", "channel": "", "rviz": "false",
                   "view": "true", "robotino_bridge": "true", "policy": ""}


def test_launch_file_names_installed_executables_and_params(monkeypatch):
    module = load_launch_file(monkeypatch)
    entities = module.generate_launch_description().args[0]
    declared = [e for e in entities if type(e).__name__ == "DeclareLaunchArgument"]
    assert {e.args[0] for e in declared} == set(LAUNCH_DEFAULTS)
    for argument in declared:  # `ros2 launch --show-args` shows a description for each
        assert len(argument.kwargs["description"]) > 10, argument.args[0]
    actions = module.suite_actions(LAUNCH_DEFAULTS)
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    assert sorted(n.kwargs["executable"] for n in nodes) == sorted(EXECUTABLES)
    for node in nodes:
        assert node.kwargs["package"] == "bha_ros" and node.kwargs["namespace"] == "bha"
        find_executable(node.kwargs["executable"])
        assert Path(node.kwargs["parameters"][0]).is_file(), node.kwargs["parameters"][0]
    assert not [a for a in actions if type(a).__name__ == "RegisterEventHandler"]  # no watchdog on sim
    can = module.suite_actions({**LAUNCH_DEFAULTS, "backend": "can", "interface": "pcan"})
    watchdog = next(a for a in can if type(a).__name__ == "ExecuteProcess")
    assert watchdog.kwargs["cmd"][0] == str(find_executable("gateway_watchdog"))
    handlers = [a for a in can if type(a).__name__ == "RegisterEventHandler"]
    assert [h.args[0].kwargs["target_action"] for h in handlers] == [watchdog]
    with pytest.raises(ValueError, match=r"launch argument 'yes': use true or false"):
        module.suite_actions({**LAUNCH_DEFAULTS, "controller": "yes"})
    # record:=false starts no recorder, record:=true one with the recorder's own naming.
    executables = lambda record: [a.kwargs.get("executable") for a in  # noqa: E731
                                  module.suite_actions({**LAUNCH_DEFAULTS, "record": record})]
    assert "recorder" not in executables("false")
    (recorder,) = [a for a in module.suite_actions({**LAUNCH_DEFAULTS, "record": "true"})
                   if a.kwargs.get("executable") == "recorder"]
    assert re.fullmatch(r"bha_\d{8}_\d{6}", recorder.kwargs["parameters"][1]["output"])


def test_launch_vents_once_more_when_the_watchdog_could_not(monkeypatch, tmp_path):
    """The launch file's handler of the watchdog's exit, called as launch would call it: after
    a clean goodbye nothing, after the watchdog's vent the launch fails, after an incomplete
    vent `bha can failsafe-vent` runs (here against the emulator on a bus shared between
    processes) and then the launch fails."""
    from bha_ros.supervision.deadman import EXIT_CLEAN, EXIT_VENT_INCOMPLETE, EXIT_VENTED

    module = load_launch_file(monkeypatch)
    on_exit = module._failsafe_after_watchdog
    with shared_can_bus(tmp_path) as bus:
        args = {"backend": "can", "can_config": "", "interface": "remote", "channel": bus}
        assert on_exit(types.SimpleNamespace(returncode=EXIT_CLEAN), args) is None
        vented = on_exit(types.SimpleNamespace(returncode=EXIT_VENTED), args)
        assert [type(a).__name__ for a in vented] == ["LogInfo", "OpaqueFunction"]
        with pytest.raises(RuntimeError, match="vented the terminal"):
            vented[1].kwargs["function"](None)
        actions = on_exit(types.SimpleNamespace(returncode=EXIT_VENT_INCOMPLETE), args)
        vent = next(a for a in actions if type(a).__name__ == "ExecuteProcess")
        cmd = vent.kwargs["cmd"]
        assert cmd[0] == str(find_executable("bha")) and "--can-config" not in cmd
        with ValveTerminalEmulator(bus, interface="remote") as emulator:
            gateway = ValveTerminalClient(CanTransport("remote", bus))
            gateway.start_closed_loop()
            gateway.set_pressures_mbar([800, 0, 0, 0, 0, 0, 0, 0])
            gateway.transport.close()  # gone without its clean stop
            run = subprocess.run(cmd, env=node_env(0), capture_output=True, text=True, timeout=60)
            assert run.returncode == 0, run.stderr
            assert not emulator.closed_loop and emulator.setpoints_mbar == [0] * 8
        # After the vent, the launch is made to end with a non-zero status.
        handler = next(a for a in actions if type(a).__name__ == "RegisterEventHandler").args[0]
        assert handler.kwargs["target_action"] is vent
        with pytest.raises(RuntimeError, match=f"status {EXIT_VENT_INCOMPLETE} without a complete vent"):
            handler.kwargs["on_exit"][0].kwargs["function"](None)
