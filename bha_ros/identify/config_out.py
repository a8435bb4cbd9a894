"""Writing the fitted configs: the model config with the fitted values, and a simulator
params file that runs the fitted arm.

The model config is copied line by line; only the `{value: ..., unit: ..., source: ...}`
entries of fitted keys are rewritten (value multiplied by its factor, source saying where
it came from), so comments and layout stay. The result is read back with the model's own
config reader before this returns, so a written file always loads.
"""
from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from bha_ros.config_file import ConfigError, Section, load_yaml
from bha_ros.errors import BhaError
from bha_ros.model.full.config import params_from_config
from bha_ros.model.full.params import FullParams

_KEY_LINE = re.compile(r"^(?P<indent>\s*)(?P<key>[A-Za-z_][A-Za-z0-9_]*):(?P<rest>.*)$")


def _number(v: float) -> str:
    return repr(float(f"{v:.6g}"))


def scaled_entries(src: str | Path, factors: Mapping[str, float]) -> dict[str, tuple[float | list[float], str]]:
    """{dotted key: (new value, unit)} for config keys multiplied by `factors`.

    Raises:
        ConfigError: a key is not a {value, unit, source} entry of `src`.
    """
    data = load_yaml(src)
    out = {}
    for key, factor in factors.items():
        node: Any = data  # a nested YAML mapping, down to the entry
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        if not (isinstance(node, dict) and "value" in node and "unit" in node):
            raise ConfigError(src, key, "expected a {value, unit, source} entry to write the fitted value into")
        value = node["value"]
        new = [v * factor for v in value] if isinstance(value, list) else value * factor
        out[key] = (new, str(node["unit"]))
    return out


def write_model_config(src: str | Path, dst: str | Path, entries: Mapping[str, tuple[float | list[float], str, str]],
                       header: str) -> FullParams:
    """Copy `src` to `dst` with `entries` ({dotted key: (value, unit, source)}) rewritten and
    `header` (one or more lines) as a comment on top; returns the parameters `dst` loads to.

    Raises:
        BhaError: a key is not found once in `src`, or the result does not load.
    """
    lines = Path(src).read_text().splitlines()
    stack: list[tuple[int, str]] = []
    found: dict[str, int] = {}
    out = []
    for line in lines:
        match = _KEY_LINE.match(line)
        if match and not line.lstrip().startswith("#"):
            indent = len(match["indent"])
            while stack and stack[-1][0] >= indent:
                stack.pop()
            stack.append((indent, match["key"]))
            dotted = ".".join(k for _, k in stack)
            if dotted in entries:
                value, unit, source = entries[dotted]
                text = "[" + ", ".join(_number(v) for v in value) + "]" if isinstance(value, list) else _number(value)
                escaped = source.replace("\\", "\\\\").replace('"', '\\"')
                line = f'{match["indent"]}{match["key"]}: {{value: {text}, unit: {unit}, source: "{escaped}"}}'
                found[dotted] = found.get(dotted, 0) + 1
        out.append(line)
    for key in entries:
        if found.get(key) != 1:
            raise BhaError(f"{src}: key {key} found {found.get(key, 0)} times (need one line "
                           "`key: {value: ..., unit: ..., source: ...}`); cannot write the fitted value")
    comment = "\n".join(f"# {h}" for h in header.splitlines())
    Path(dst).write_text(comment + "\n" + "\n".join(out) + "\n")
    root = Section.from_file(dst)
    root.string("model", allowed=("full",))
    return params_from_config(root)


def write_simulator_params(dst: str | Path, model_config: Path, valve: tuple[float, float], header: str) -> None:
    """A ros__parameters file for the simulator node: the fitted model config and valves."""
    comment = "\n".join(f"# {h}" for h in header.splitlines())
    Path(dst).write_text(
        f"{comment}\n"
        "# ros2 run bha_ros simulator --ros-args --params-file <this file>\n"
        "/**:\n"
        "  ros__parameters:\n"
        "    model: full\n"
        f"    model_config: {str(model_config.resolve())!r}\n"
        f"    valve_time_constant: {_number(valve[0])}   # s\n"
        f"    valve_rate_limit: {_number(valve[1])}   # Pa/s\n")


def read_valve_params(path: str | Path) -> tuple[float, float]:
    """valve_time_constant (s) and valve_rate_limit (Pa/s) from a simulator params file.

    Raises:
        ConfigError: the file or one of the two parameters is missing or not a number >= 0.
    """
    data = load_yaml(path)
    params = next((v.get("ros__parameters") for v in data.values() if isinstance(v, dict)
                   and isinstance(v.get("ros__parameters"), dict)), None)
    if params is None:
        raise ConfigError(path, None,
                          "no ros__parameters section (a simulator params file, e.g. config/simulator.yaml)")
    out = []
    for name in ("valve_time_constant", "valve_rate_limit"):
        value = params.get(name)
        if isinstance(value, str):  # PyYAML reads 1.5e6 (no dot) as a string; ROS reads a number
            try:
                value = float(value)
            except ValueError:
                pass
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
            raise ConfigError(path, f"ros__parameters.{name}", f"must be a number >= 0, got {value!r}")
        out.append(float(value))
    return out[0], out[1]
