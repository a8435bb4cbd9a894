"""Recording stand-ins for the ROS launch API (launch is not on PyPI): the installed launch
file imports against them, and a test reads what it would launch from their arguments."""
from __future__ import annotations

import importlib.util
import sys
import types

from bha_ros.share import share_file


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
        "launch.event_handlers": ["OnProcessExit"],
        "launch.substitutions": [],
        "launch_ros.actions": ["Node"],
    }
    for module, classes in names.items():
        mod = types.ModuleType(module)
        for cls in classes:
            setattr(mod, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module, mod)
    sys.modules["launch.substitutions"].LaunchConfiguration = _LaunchConfiguration
    monkeypatch.setitem(sys.modules, "launch_ros", types.ModuleType("launch_ros"))


def load_launch_file(monkeypatch):
    """launch/bha.launch.py as installed, imported against the stand-ins."""
    _stub_launch_api(monkeypatch)
    path = share_file("launch/bha.launch.py")
    assert path.is_file(), "launch file not installed to share/bha_ros/launch"
    spec = importlib.util.spec_from_file_location("bha_launch", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
