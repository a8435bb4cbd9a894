"""Markdown tables of every node's parameters, from the same tables the nodes declare.

`python -m bha_ros.nodes.param_table` prints them; README.md carries the output between
`<!-- params:begin -->` and `<!-- params:end -->` (a test keeps the two equal).
"""
from __future__ import annotations

import importlib

NODES = ("simulator", "pressure_command", "controller", "estimator", "recorder", "robotino_bridge")


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def _range(spec) -> str:
    if spec.choices:
        return " / ".join(spec.choices)
    if spec.minimum is None and spec.maximum is None:
        return ""
    return f"{_fmt(spec.minimum)} .. {_fmt(spec.maximum)}"


def tables() -> str:
    out = []
    for node in NODES:
        params = importlib.import_module(f"bha_ros.nodes.{node}").PARAMS
        out += [f"**{node}**", "", "| parameter | default | range | run-time change | meaning |",
                "|---|---|---|---|---|"]
        for s in params:
            out.append(f"| `{s.name}` | `{_fmt(s.default)}` | {_range(s)} | {'no' if s.read_only else 'yes'} "
                       f"| {s.description} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


if __name__ == "__main__":
    print(tables(), end="")
