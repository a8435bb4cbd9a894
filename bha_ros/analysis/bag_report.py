"""`bha plot`: figures and a summary of a recorded bag of the bha topics.

Topics are found by message type and name suffix (any namespace, bag_topics): `.../arm_state`
(bha_msgs/ArmState), `.../tip_pose` (geometry_msgs/PoseStamped), `.../pressure` and
`.../pressure_setpoint` (bha_msgs/BellowsPressures), `.../tip_target`
(geometry_msgs/PointStamped), `.../tip_wrench` (geometry_msgs/WrenchStamped). Their time
axis is the header stamps when they form one clock, else the receive times (bag_series).

Writes tip_response.png and backbone.png (the seed paper's figures, from
bha_ros.analysis.plots), pressures.png, tracking.png when tip targets were recorded
(bag_figures), and summary.json, a report for people (figures rounded to what they mean:
ms, 0.01 mm; bag_metrics): duration and message counts; for a free vibration (no targets,
no load changes, a constant set-point) the dominant period of the tip; for step targets, per
target the error at the end of its hold, the time to within 2 mm and the overshoot; per tip
load step the peak deviation and the recovery time (bha_ros.analysis.step_response).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from bha_ros.analysis.bag_figures import pressures_figure, save_figure, tracking_figure
from bha_ros.analysis.bag_metrics import forcing, load_steps, response_report, rounded, tip_period, tracking_error
from bha_ros.analysis.bag_series import backbone_frames, held, read_series, time_axis
from bha_ros.analysis.bag_topics import find_topics
from bha_ros.analysis.plots import backbones_figure, tip_response_figure
from bha_ros.analysis.step_response import DEFAULT_TOLERANCE_M
from bha_ros.bag.errors import BagError
from bha_ros.bag.reader import BagReader
from bha_ros.paths import make_output_dir


def plot_bag(bag: BagReader, out_dir: str | Path, *, namespace: str | None = None,
             figures: dict[str, Figure] | None = None) -> tuple[list[Path], list[str]]:
    """Write the figures and summary.json of an open bag into `out_dir` (created if missing);
    `figures`, when given, receives each figure by its file name (to read its axes).

    Returns:
        The files written, and a note for every figure that could not be drawn (its topic
        is not in the bag).

    Raises:
        BagError: none of the bha topics is in the bag, a topic name is ambiguous, or
            `out_dir` cannot be created.
    """
    topics = find_topics(bag, namespace)
    if not any(vars(topics).values()):
        have = ", ".join(f"{t.name} ({t.msgtype})" for t in bag.topics.values()) or "none"
        raise BagError(f"bag {bag.path} has none of the bha topics (arm_state, tip_pose, pressure, "
                       f"pressure_setpoint, tip_target); its topics: {have}")
    out = make_output_dir(out_dir, "output directory")
    series = read_series(bag, topics)
    present = [s for s in series.values() if s.values]
    times, time_source = time_axis(present)
    t_of = {s.topic: t for s, t in zip(present, times)}
    source = f"bag {bag.path.name}"  # in the PNGs' metadata: titles say what is drawn, not where from
    written: list[Path] = []
    drawn = figures if figures is not None else {}

    def save(fig: Figure, file_name: str) -> None:
        drawn[file_name] = fig
        written.append(save_figure(fig, out / file_name, source))

    notes: list[str] = []
    summary: dict = {
        "bag": str(bag.path),
        "duration_s": rounded(bag.duration_ns / 1e9, 3),
        "message_counts": {t.name: t.message_count for t in sorted(bag.topics.values(), key=lambda t: t.name)},
        "time_source": time_source,
        "topics": {k: v for k, v in vars(topics).items() if v},
    }

    tip = series.get("tip")
    if tip is not None and len(tip.values) >= 2:
        tip_t, tip_xyz = t_of[tip.topic], np.asarray(tip.values)
        save(tip_response_figure(tip_t, tip_xyz, "Tip response", tip.topic), "tip_response.png")
        forced = forcing(series)
        if forced:
            summary["dominant_period_s"] = None
            summary["dominant_period_note"] = f"not a free vibration ({forced}): no dominant period"
        else:
            period, axis, why = tip_period(tip_t, tip_xyz)
            summary["dominant_period_s"] = rounded(period, 3)
            summary["dominant_period_axis"] = axis
            if why:
                summary["dominant_period_note"] = why
    else:
        notes.append("tip_response.png not drawn: no .../arm_state or .../tip_pose messages")
        summary["dominant_period_s"] = None

    if topics.arm_state and tip is not None and tip.topic == topics.arm_state and tip.values:
        frames = backbone_frames(bag, topics.arm_state, t_of[tip.topic])
        save(backbones_figure(frames, "Bellows backbones"), "backbone.png")
    else:
        notes.append("backbone.png not drawn: no .../arm_state (bha_msgs/msg/ArmState) messages")

    measured, setpoint = [(t_of[s.topic], np.asarray(s.values)) if s is not None and s.values else None
                          for s in (series.get("pressure"), series.get("pressure_setpoint"))]
    if setpoint is not None:
        setpoint = (setpoint[0], held(setpoint[1]))  # a channel a set-point leaves out keeps its value
    if measured is not None or setpoint is not None:
        with_end_effector = any(d is not None and np.any(np.isfinite(d[1][:, 6:])) for d in (measured, setpoint))
        title = "Valve channel pressures" if with_end_effector else "Bellows pressures"
        save(pressures_figure(measured, setpoint, title), "pressures.png")
    else:
        notes.append("pressures.png not drawn: no .../pressure or .../pressure_setpoint messages")

    target = series.get("tip_target")
    if target is not None and target.values and tip is not None and len(tip.values) >= 2:
        target_t, target_xyz = t_of[target.topic], np.asarray(target.values)
        error = tracking_error(t_of[tip.topic], np.asarray(tip.values), target_t, target_xyz)
        save(tracking_figure(t_of[tip.topic], np.asarray(tip.values), target_t, target_xyz, error, "Tip tracking",
                             loads=load_steps(series, t_of), tolerance_m=DEFAULT_TOLERANCE_M), "tracking.png")
    if tip is not None and len(tip.values) >= 2:
        summary.update(response_report(t_of[tip.topic], np.asarray(tip.values), series, t_of))

    if notes:
        summary["notes"] = notes
    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    written.append(summary_path)
    return written, notes
