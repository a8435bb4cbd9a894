"""The gateway's backends by name, each in its own module, imported only when chosen
(python-can is needed by the CAN backend alone).

A new backend: a module here with a `GatewayBackend` subclass, and a line in `_REGISTRY`.
"""
from __future__ import annotations

from importlib import import_module

from bha_ros.command.backend import GatewayBackend
from bha_ros.errors import BhaError

# name -> (module, class): the python-can way of choosing an interface by name.
_REGISTRY: dict[str, tuple[str, str]] = {
    "sim": ("bha_ros.command.backends.sim", "SimBackend"),
    "can": ("bha_ros.command.backends.can", "CanBackend"),
}
BACKEND_NAMES: tuple[str, ...] = tuple(_REGISTRY)


def backend_class(name: str) -> type[GatewayBackend]:
    """The backend class registered as `name`.

    Raises:
        BhaError: no backend of that name (the message lists the known ones).
    """
    try:
        module, cls = _REGISTRY[name]
    except KeyError:
        raise BhaError(f"backend {name!r} is not known; known: {', '.join(BACKEND_NAMES)}") from None
    backend = getattr(import_module(module), cls)
    assert issubclass(backend, GatewayBackend) and backend.name == name
    return backend
