"""docs/figures/architecture.png: the runtime graph of the suite for both backends.

The graph is the data below (GRAPH): processes, and the topics / links between them; the
test test/test_architecture.py checks every topic edge against the nodes' source (each
topic is published by its source node and subscribed by its destination node).

    python scripts/figure_architecture.py [--out docs/figures/architecture.png]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

ROOT = Path(__file__).resolve().parents[1]

# Box positions (x, y in axes units) per backend; names in brackets are not ROS nodes.
_COMMON_NODES = {"you / bha send": (0.13, 0.88), "controller": (0.13, 0.42), "pressure_command": (0.50, 0.70)}
NODES = {
    "sim": {**_COMMON_NODES, "simulator": (0.86, 0.42), "recorder": (0.86, 0.10), "estimator": (0.50, 0.22),
            "[RViz / Foxglove]": (0.47, 0.47)},
    "can": {**_COMMON_NODES, "[valve terminal]": (0.86, 0.70), "[motion capture]": (0.13, 0.10),
            "[bringup supervisor]": (0.86, 0.42), "recorder": (0.61, 0.42), "estimator": (0.42, 0.10),
            "[pot driver]": (0.86, 0.10)},
}
HALF_W, HALF_H = 0.11, 0.05  # box half sizes, axes units
# (source, destination, label, kind): kind "topic" edges are checked against the code; kind
# "param" is a topic the destination takes from a parameter (the estimator's pressure_topic);
# "viewer" is a topic the source publishes for tools outside the suite (checked: published).
_COMMON_EDGES = [
    ("you / bha send", "pressure_command", "pressure_setpoint", "external"),
    ("controller", "pressure_command", "pressure_setpoint", "topic"),
    ("pressure_command", "controller", "setpoint_status", "topic"),
    ("pressure_command", "you / bha send", "setpoint_status", "external"),
    ("you / bha send", "controller", "tip_target; actions move_tip,\ngripper_cmd, rotate", "external"),
]
GRAPH = {
    "sim": _COMMON_EDGES + [
        ("pressure_command", "simulator", "sim/pressure_command", "topic"),
        ("simulator", "estimator", "string_pots", "topic"),
        ("simulator", "estimator", "pressure_readback", "param"),
        ("estimator", "controller", "tip_estimate", "topic"),
        ("simulator", "recorder", "arm_state, tip_pose, pressure, ...", "all"),
        ("simulator", "[RViz / Foxglove]", "/tf, markers,\nrobot_description", "viewer"),
        ("controller", "[RViz / Foxglove]", "tracking_markers", "viewer"),
    ],
    "can": _COMMON_EDGES + [
        ("pressure_command", "[valve terminal]", "CAN: set-points,\nread-back", "can link"),
        ("[motion capture]", "controller", "or feedback:=TOPIC", "external"),
        ("[pot driver]", "estimator", "string_pots", "external"),
        ("pressure_command", "estimator", "pressure", "param"),
        ("estimator", "controller", "tip_estimate", "topic"),
        ("[bringup supervisor]", "[valve terminal]", "failsafe vent if the gateway dies", "can"),
        ("pressure_command", "recorder", "pressure, pressure_setpoint, ...", "all"),
    ],
}
TITLES = {"sim": "backend sim: the simulator is the arm", "can": "backend can: the real valve terminal"}


def _border(centre: tuple[float, float], towards: tuple[float, float]) -> tuple[float, float]:
    """Where the line from a box's centre towards another point leaves the box."""
    dx, dy = towards[0] - centre[0], towards[1] - centre[1]
    t = min(HALF_W / abs(dx) if dx else float("inf"), HALF_H / abs(dy) if dy else float("inf"))
    return centre[0] + t * dx, centre[1] + t * dy


def _draw(ax, backend: str) -> None:
    ax.set(xlim=(0, 1), ylim=(0, 1), title=TITLES[backend])
    ax.axis("off")
    for name, (x, y) in NODES[backend].items():
        external = name.startswith("[") or name.startswith("you")
        ax.add_patch(FancyBboxPatch((x - HALF_W, y - HALF_H), 2 * HALF_W, 2 * HALF_H, boxstyle="round,pad=0.01",
                                    fc="#eeeeee" if external else "#cfe2f3", ec="black", lw=1))
        ax.text(x, y, name.strip("[]"), ha="center", va="center", fontsize=8)
    seen: dict[tuple[str, str], int] = {}
    for src, dst, label, kind in GRAPH[backend]:
        (x0, y0), (x1, y1) = _border(NODES[backend][src], NODES[backend][dst]), \
            _border(NODES[backend][dst], NODES[backend][src])
        pair = (min(src, dst), max(src, dst))
        bend = 0.25 * seen.get(pair, 0)
        seen[pair] = seen.get(pair, 0) + 1
        style = {"can": "-", "can link": "-", "topic": "-", "param": "-", "external": "--", "all": ":",
                 "viewer": "--"}[kind]
        ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1), arrowstyle="<|-|>" if kind == "can link" else "-|>",
                                     mutation_scale=12,
                                     shrinkA=3, shrinkB=3, ls=style, lw=1.2,
                                     color="#b45f06" if kind.startswith("can") else "black",
                                     connectionstyle=f"arc3,rad={bend}"))
        ax.text((x0 + x1) / 2 + bend * (y1 - y0) * 0.5, (y0 + y1) / 2 + 0.025 - bend * (x1 - x0) * 0.5, label,
                ha="center", fontsize=7,
                bbox={"fc": "white", "ec": "none", "pad": 0.5})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "figures" / "architecture.png")
    args = parser.parse_args(argv)
    fig = Figure(figsize=(13.0, 5.0))
    FigureCanvasAgg(fig)
    for ax, backend in zip(fig.subplots(1, 2), ("sim", "can")):
        _draw(ax, backend)
    fig.text(0.5, 0.02, "solid: topic or CAN link; dashed: from or to tools outside the suite; dotted: the recorder "
             "takes every topic under the namespace. All topics relative to the namespace (default /bha).",
             ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
