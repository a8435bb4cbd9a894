"""What `ros2 run` and `ros2 launch` would do, checked without ros2cli and launch.

`ros2 run bha_ros X` resolves X through the ament index to <prefix>/lib/bha_ros/X; these
tests do exactly that lookup, start the file found and see the node on the graph. The
launch file is imported with recording stand-ins for the launch API (launch is not on
PyPI), and everything it names must exist in the install.
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
import types
from pathlib import Path

import pytest

from bha_ros.bringup import find_executable, share_file
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.can.transport import CanTransport, ValveTerminalClient
from bha_ros.errors import BhaError
from ros_harness import NodeProcesses, Probe, node_env, shared_can_bus
from waiting import wait_until

EXECUTABLES = ("simulator", "pressure_command", "controller", "recorder", "estimator")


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
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


class _LaunchConfiguration(_Recorded):
    """Stand-in whose perform(context) looks the argument up in a dict context."""

    def perform(self, context: dict) -> str:
        return context[self.args[0]]


def _stub_launch_api(monkeypatch) -> None:
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "ExecuteProcess", "LogInfo", "OpaqueFunction",
                           "RegisterEventHandler"],
        "launch.conditions": ["IfCondition"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.substitutions": ["PathJoinSubstitution", "PythonExpression"],
        "launch_ros.actions": ["Node"],
        "launch_ros.parameter_descriptions": ["ParameterValue"],
        "launch_ros.substitutions": ["FindPackageShare"],
    }
    for module, classes in names.items():
        mod = types.ModuleType(module)
        for cls in classes:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, mod)
    sys.modules["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    monkeypatch.setitem(sys.modules, "launch_ros", types.ModuleType("launch_ros"))


def _load_launch_file(monkeypatch):
    _stub_launch_api(monkeypatch)
    path = share_file("launch/bha.launch.py")
    assert path.is_file(), "launch file not installed to share/bha_ros/launch"
    spec = importlib.util.spec_from_file_location("bha_launch", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_launch_file_names_installed_executables_and_params(monkeypatch):
    module = _load_launch_file(monkeypatch)
    description = module.generate_launch_description()
    entities = description.args[0]
    nodes = [e for e in entities if type(e).__name__ == "Node"]
    assert sorted(n.kwargs["executable"] for n in nodes) == sorted(EXECUTABLES)
    declared = {e.args[0] for e in entities if type(e).__name__ == "DeclareLaunchArgument"}
    assert {"backend", "model", "namespace"} <= declared
    for node in nodes:
        assert node.kwargs["package"] == "bha_ros"
        find_executable(node.kwargs["executable"])
        params_file = node.kwargs["parameters"][0].args[0][-1]
        assert share_file(f"config/{params_file}").is_file(), params_file

    controller = next(n for n in nodes if n.kwargs["executable"] == "controller")
    assert controller.kwargs["remappings"][0][0] == "tip_pose"
    assert {"tip_pose", "can_config", "interface", "channel"} <= declared
    handlers = [e for e in entities if type(e).__name__ == "RegisterEventHandler"]
    gateway = next(n for n in nodes if n.kwargs["executable"] == "pressure_command")
    assert [h.args[0].kwargs["target_action"] for h in handlers] == [gateway]


def test_launch_failsafe_vents_the_terminal_after_a_gateway_crash(monkeypatch, tmp_path):
    """The launch file's exit handler, called as launch would call it after a SIGKILL; the
    command it returns is run here against the emulator on a bus shared between processes."""
    module = _load_launch_file(monkeypatch)
    crashed = types.SimpleNamespace(returncode=-9)
    on_exit = module._failsafe_on_gateway_exit
    with shared_can_bus(tmp_path) as bus:
        args = {"backend": "can", "can_config": "", "interface": "remote", "channel": bus}
        assert on_exit(types.SimpleNamespace(returncode=0), args) is None  # a clean stop vented itself
        assert on_exit(crashed, {**args, "backend": "sim"}) is None
        actions = on_exit(crashed, args)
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
        with pytest.raises(RuntimeError, match="status -9"):
            handler.kwargs["on_exit"][0].kwargs["function"](None)
