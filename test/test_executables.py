"""What `ros2 run` and `ros2 launch` would do, checked without ros2cli and launch.

`ros2 run bha_ros X` resolves X through the ament index to <prefix>/lib/bha_ros/X; these
tests do exactly that lookup, start the file found and see the node on the graph. The
launch file is imported with recording stand-ins for the launch API (launch is not on
PyPI), and everything it names must exist in the install.
"""
from __future__ import annotations

import importlib.util
import sys
import types
from pathlib import Path

import pytest

from bha_ros.bringup import find_executable, share_file
from bha_ros.errors import BhaError
from ros_harness import NodeProcesses, Probe, wait_until

EXECUTABLES = ("simulator", "pressure_command", "controller", "recorder")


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
    ("recorder", ["-p", "output:={tmp}/bag"]),
])
def test_started_executable_comes_up_on_the_graph(name, args, ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.start(name, *[a.format(tmp=tmp_path) for a in args])
    probe = Probe(ros_domain_id)
    try:
        wait_until(lambda: (name, "/bha") in probe.node.get_node_names_and_namespaces(),
                   60, f"{name} on the ROS graph")
    finally:
        probe.close()
        code = nodes.stop(name)
    assert code == 0, nodes.log(name)


@pytest.mark.ros
@pytest.mark.parametrize("remap,expected", [(None, "/bha"), ("arm2", "/arm2")])
def test_default_namespace_is_bha_and_remappable(remap, expected, ros_domain_id, tmp_path):
    nodes = NodeProcesses(ros_domain_id, tmp_path)
    nodes.start("pressure_command", namespace=remap)
    probe = Probe(ros_domain_id)
    try:
        wait_until(lambda: ("pressure_command", expected) in probe.node.get_node_names_and_namespaces(),
                   60, f"pressure_command in {expected}")
    finally:
        probe.close()
        assert nodes.stop("pressure_command") == 0


# --- the launch file -----------------------------------------------------------------------
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs


def _stub_launch_api(monkeypatch) -> None:
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "LogInfo", "OpaqueFunction"],
        "launch.conditions": ["IfCondition"],
        "launch.substitutions": ["LaunchConfiguration", "PathJoinSubstitution", "PythonExpression"],
        "launch_ros.actions": ["Node"],
        "launch_ros.substitutions": ["FindPackageShare"],
    }
    for module, classes in names.items():
        mod = types.ModuleType(module)
        for cls in classes:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, mod)
    monkeypatch.setitem(sys.modules, "launch_ros", types.ModuleType("launch_ros"))


def test_launch_file_names_installed_executables_and_params(monkeypatch):
    _stub_launch_api(monkeypatch)
    path = share_file("launch/bha.launch.py")
    assert path.is_file(), "launch file not installed to share/bha_ros/launch"
    spec = importlib.util.spec_from_file_location("bha_launch", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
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
