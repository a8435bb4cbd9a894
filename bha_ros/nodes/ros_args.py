"""The parameter sources a node is started with (`--params-file`, `-p`), checked before rcl.

rcl reports a malformed `-p`, a missing params file or bad YAML as a long RCLError at
rclpy.init, and silently ignores a YAML file that holds no `ros__parameters`. This module
reads the same arguments first and turns each mistake into one line naming the file or the
argument; it also remembers what came from where, so an unknown parameter can be traced
back to its file. No rclpy here.
"""
from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from bha_ros.config_file import ConfigError, read_yaml, yaml_problem
from bha_ros.errors import BhaError

# rcl's options that take a value (skipped, so their value is not read as an option).
_OPTIONS_WITH_VALUE = frozenset({"-r", "--remap", "-e", "--enclave", "--log-level", "--log-config-file",
                                 "--log-file-name"})
_PARAM_NAME = re.compile(r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")
_NODE_PATTERN = re.compile(r"^[A-Za-z0-9_/*]+$")
_PARAMS_KEY = "ros__parameters"
_LAYOUT = "expected <node name>: {ros__parameters: {<parameter>: <value>}}"


@dataclass(frozen=True)
class ParamsFile:
    """One `--params-file`: its parameters by node-name pattern (`/**`, `/bha/simulator`)."""

    path: Path
    nodes: dict[str, dict[str, Any]]


@dataclass(frozen=True)
class Override:
    """One `-p [node:]name:=value`: as given, and the node and parameter it names."""

    text: str
    node: str | None
    name: str


@dataclass(frozen=True)
class ParamSources:
    """Every params file and `-p` override of a command line, in the order given."""

    files: tuple[ParamsFile, ...] = ()
    overrides: tuple[Override, ...] = ()

    def origin(self, node_fqn: str, name: str) -> str | None:
        """Where the value of `name` for the node `node_fqn` comes from, as rcl resolves it
        (a `-p` wins over params files, a later file over an earlier one); None if from
        neither (e.g. overrides handed to the Node constructor)."""
        for o in reversed(self.overrides):
            if o.name == name and (o.node is None or _matches(o.node, node_fqn)):
                return f"-p {o.text}"
        for f in reversed(self.files):
            if any(name in params for pattern, params in f.nodes.items() if _matches(pattern, node_fqn)):
                return f"params file {f.path}"
        return None


def parse_ros_args(argv: Sequence[str]) -> ParamSources:
    """Read and check the params files and `-p` overrides in the `--ros-args` parts of argv.

    Values are left to rcl (its YAML typing differs from PyYAML's: `2e5` is a number);
    what it refuses is reported by run_node in one line too.

    Raises:
        BhaError: a params file is missing, unreadable, not UTF-8, not YAML or not laid out
            as a params file; a `-p` has no name, no value, or a value that is not YAML.
    """
    files: list[ParamsFile] = []
    overrides: list[Override] = []
    in_ros_args = False
    items = list(argv)
    i = 0
    while i < len(items):
        arg = items[i]
        i += 1
        if arg == "--ros-args":
            in_ros_args = True
            continue
        if not in_ros_args:
            continue
        if arg == "--":
            in_ros_args = False
        elif arg in ("-p", "--param", "--params-file") or arg in _OPTIONS_WITH_VALUE:
            if i >= len(items):
                raise BhaError(f"{arg} needs a value after it")
            value = items[i]
            i += 1
            if arg == "--params-file":
                files.append(read_params_file(Path(value)))
            elif arg in ("-p", "--param"):
                overrides.append(parse_override(value))
    return ParamSources(tuple(files), tuple(overrides))


def parse_override(text: str) -> Override:
    """`[node:]name:=value` of a `-p`, checked as rcl checks it.

    Raises:
        BhaError: no `:=`, an empty or malformed name, or an empty or unparsable value.
    """
    usage = "write -p name:=value, e.g. -p max_pressure:=100000.0"
    if ":=" not in text:
        raise BhaError(f"-p {text}: no ':=' in it; {usage}")
    target, raw = text.split(":=", 1)
    node, _, name = target.rpartition(":")
    if not name:
        raise BhaError(f"-p {text}: no parameter name before ':='; {usage}")
    if not _PARAM_NAME.match(name):
        raise BhaError(f"-p {text}: {name!r} is not a parameter name (letters, digits, _ and .); {usage}")
    if node and not _NODE_PATTERN.match(node):
        raise BhaError(f"-p {text}: {node!r} is not a node name")
    if not raw.strip():
        raise BhaError(f"-p {text}: no value after ':='; {usage}")
    try:
        yaml.safe_load(raw)
    except yaml.YAMLError as exc:
        raise BhaError(f"-p {text}: the value is not valid YAML ({yaml_problem(exc)})") from None
    return Override(text, node or None, name)


def read_params_file(path: Path) -> ParamsFile:
    """Load a ROS 2 params file and flatten each node's parameters (`a: {b: 1}` -> `a.b`).

    Raises:
        BhaError: the file is missing, unreadable, not UTF-8, not YAML, or not a params file.
    """
    where = f"params file {path}"
    try:
        data = read_yaml(path)
    except ConfigError as exc:
        raise BhaError(f"params file {exc}") from None
    if not isinstance(data, dict) or not data:
        raise BhaError(f"{where}: not a ROS params file ({'empty' if not data else 'not a mapping'}); {_LAYOUT}")
    nodes: dict[str, dict[str, Any]] = {}
    _collect_nodes(where, data, "", nodes)
    return ParamsFile(path, nodes)


def _collect_nodes(where: str, data: dict, prefix: str, nodes: dict[str, dict[str, Any]]) -> None:
    for key, value in data.items():
        if key == _PARAMS_KEY:
            if not prefix:
                raise BhaError(f"{where}: {_PARAMS_KEY} must be under a node name; {_LAYOUT}")
            if not isinstance(value, dict):
                raise BhaError(f"{where}: {_PARAMS_KEY} under {prefix!r} must be a mapping of parameters; {_LAYOUT}")
            params: dict[str, Any] = {}
            _flatten(value, "", params)
            nodes.setdefault(prefix, {}).update(params)
        elif isinstance(value, dict):
            _collect_nodes(where, value, f"{prefix}/{str(key).strip('/')}", nodes)
        else:
            under = f" under {prefix!r}" if prefix else ""
            raise BhaError(f"{where}: not a ROS params file: key {key!r}{under} holds {value!r} outside "
                           f"{_PARAMS_KEY}; {_LAYOUT}")
    if not prefix and not nodes:
        raise BhaError(f"{where}: not a ROS params file (no {_PARAMS_KEY}); {_LAYOUT}")


def _flatten(data: dict, prefix: str, out: dict[str, Any]) -> None:
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            _flatten(value, name + ".", out)
        else:
            out[name] = value


def _matches(pattern: str, node_fqn: str) -> bool:
    """rcl's node-name matching: `/**` any number of namespace levels, `*` one name."""
    regex = re.escape(pattern if pattern.startswith("/") else "/" + pattern)
    regex = regex.replace(r"/\*\*", r"(/[^/]+)*").replace(r"\*", r"[^/]+")
    return re.fullmatch(regex, node_fqn) is not None
