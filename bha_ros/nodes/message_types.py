"""The generated Python class of a ROS type named as in a bag or on the graph (for raw
subscriptions: the recorder, the viewer)."""
from __future__ import annotations

import importlib

from bha_ros.errors import BhaError


def message_class(msgtype: str) -> type:
    """The generated Python class of `msgtype` ("pkg/msg/Name", "pkg/action/X_...",
    "pkg/srv/X_...")."""
    try:
        pkg, kind, name = msgtype.split("/")
        module = importlib.import_module(f"{pkg}.{kind}")
        if hasattr(module, name):
            return getattr(module, name)
        # An action's X_FeedbackMessage (topic _action/feedback) is not exported by pkg.action:
        # it is in the module that defines X (pkg.action._x).
        owner = getattr(module, name.split("_", 1)[0])
        return getattr(importlib.import_module(owner.__module__), name)
    except (ValueError, ImportError, AttributeError):
        raise BhaError(f"message type {msgtype} is not importable") from None
