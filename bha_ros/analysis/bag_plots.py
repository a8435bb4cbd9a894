"""`bha plot`: figures and a summary of a recorded bag of the bha topics.

Topics are found by message type and name suffix (any namespace): `.../arm_state`
(bha_msgs/ArmState), `.../tip_pose` (geometry_msgs/PoseStamped), `.../pressure` and
`.../pressure_setpoint` (bha_msgs/BellowsPressures), `.../tip_target`
(geometry_msgs/PointStamped), `.../tip_wrench` (geometry_msgs/WrenchStamped).

Time axis: the messages' header stamps when they form one clock (the simulator stamps with
simulated time, so periods are the model's even when it ran slower than real time), else
the receive times; in seconds from the earliest message used.

Writes tip_response.png and backbone.png (the seed paper's figures, from
bha_ros.analysis.plots), pressures.png, tracking.png when tip targets were recorded, and
summary.json, a report for people (figures rounded to what they mean: ms, 0.01 mm):
duration and message counts; for a free vibration (no targets, no load changes, a constant
set-point) the dominant period of the tip; for step targets, per target the error at the end
of its hold, the time to within 2 mm and the overshoot; per tip load step the peak deviation
and the recovery time (bha_ros.analysis.step_response).
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bha_ros.analysis.plots import plot_backbones, plot_tip_response
from bha_ros.analysis.signal import dominant_period_s
from bha_ros.analysis.step_response import DEFAULT_TOLERANCE_M, disturbance_metrics, step_metrics
from bha_ros.bag.errors import BagError
from bha_ros.bag.reader import BagReader
from bha_ros.errors import BhaError
from bha_ros.model.interface import BELLOWS_NAMES
from bha_ros.paths import make_output_dir

ARM_STATE = "bha_msgs/msg/ArmState"
TIP_POSE = "geometry_msgs/msg/PoseStamped"
PRESSURES = "bha_msgs/msg/BellowsPressures"
TIP_TARGET = "geometry_msgs/msg/PointStamped"
TIP_WRENCH = "geometry_msgs/msg/WrenchStamped"
# The controller's move_tip server publishes its goals on .../move_tip/_action/send_goal/_service_event.
MOVE_TIP_GOAL = "bha_msgs/action/MoveTip_SendGoal_Event"
_REQUEST_RECEIVED = 1  # service_msgs/ServiceEventInfo: the server's copy of a goal request
# Number of instants drawn in backbone.png, evenly spread over the recording.
BACKBONE_FRAMES = 6
# Largest ratio of header-stamp span to receive-time span still taken as one clock.
_MAX_CLOCK_RATIO = 100
_DPI = 120


@dataclass
class TopicSeries:
    """Samples of one topic: stamps (header ns, receive ns) and per-message values."""

    topic: str
    header_ns: list[int] = field(default_factory=list)
    log_ns: list[int] = field(default_factory=list)
    values: list = field(default_factory=list)



@dataclass
class BagTopics:
    """The bha topics found in a bag (None where absent)."""

    arm_state: str | None
    tip_pose: str | None
    pressure: str | None
    pressure_setpoint: str | None
    tip_target: str | None
    tip_wrench: str | None = None
    move_tip_goals: str | None = None


def find_topic(bag: BagReader, msgtype: str, suffix: str, namespace: str | None = None) -> str | None:
    """The topic of type `msgtype` whose last name segment is `suffix` (optionally under
    `namespace`), or None.

    Raises:
        BagError: several topics match (e.g. two arms): the message lists them and asks
            for a namespace.
    """
    prefix = None if namespace is None else "/" + namespace.strip("/") + "/"
    matches = sorted(
        t.name for t in bag.topics.values()
        if t.msgtype == msgtype and t.name.rsplit("/", 1)[-1] == suffix
        and (prefix is None or t.name.startswith(prefix))
    )
    if len(matches) > 1:
        raise BagError(f"several {msgtype} topics end in /{suffix}: {', '.join(matches)}; choose one with --namespace")
    return matches[0] if matches else None


def find_topics(bag: BagReader, namespace: str | None = None) -> BagTopics:
    """Every bha topic of the bag, by type and suffix."""
    return BagTopics(
        arm_state=find_topic(bag, ARM_STATE, "arm_state", namespace),
        tip_pose=find_topic(bag, TIP_POSE, "tip_pose", namespace),
        pressure=find_topic(bag, PRESSURES, "pressure", namespace),
        pressure_setpoint=find_topic(bag, PRESSURES, "pressure_setpoint", namespace),
        tip_target=find_topic(bag, TIP_TARGET, "tip_target", namespace),
        tip_wrench=find_topic(bag, TIP_WRENCH, "tip_wrench", namespace),
        move_tip_goals=find_topic(bag, MOVE_TIP_GOAL, "_service_event", namespace),
    )


def _stamp_ns(obj: Any) -> int:
    return int(obj.header.stamp.sec) * 1_000_000_000 + int(obj.header.stamp.nanosec)


def _position(p: Any) -> tuple[float, float, float]:
    return (float(p.x), float(p.y), float(p.z))


def _pressures_in_order(obj: Any) -> np.ndarray:
    """(6,) gauge pressures, Pa, in BELLOWS_NAMES order (NaN for a channel not in the message)."""
    values = np.asarray(obj.pressures, dtype=float)
    names = list(obj.names) if len(obj.names) else list(BELLOWS_NAMES[: len(values)])
    out = np.full(len(BELLOWS_NAMES), np.nan)
    for name, value in zip(names, values):
        if name in BELLOWS_NAMES:
            out[BELLOWS_NAMES.index(name)] = value
    return out


def read_series(bag: BagReader, topics: BagTopics) -> dict[str, TopicSeries]:
    """One pass over the bag: tip positions (m), pressures (Pa), targets (m) per topic.

    Keys: "tip" (from arm_state, else tip_pose), "pressure", "pressure_setpoint", "tip_target",
    "tip_wrench" (force and torque, N and N m). "tip_target" holds the targets streamed on
    tip_target and the targets of the move_tip goals (as the server received them, stamped
    with its clock) in the order they arrived: both are what the controller was asked to track.
    """
    tip_topic = topics.arm_state or topics.tip_pose
    found = {
        tip_topic: "tip",
        topics.pressure: "pressure",
        topics.pressure_setpoint: "pressure_setpoint",
        topics.move_tip_goals: "tip_target",
        topics.tip_target: "tip_target",
        topics.tip_wrench: "tip_wrench",
    }
    wanted = {topic: key for topic, key in found.items() if topic is not None}
    series = {key: TopicSeries(topic) for topic, key in wanted.items()}
    for message, obj in bag.decoded(list(wanted)):
        key = wanted[message.topic]
        s = series[key]
        if message.topic == topics.move_tip_goals:
            if obj.info.event_type != _REQUEST_RECEIVED or not len(obj.request):
                continue  # the response, or an event without its contents
            stamp = obj.info.stamp
            s.header_ns.append(int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec))
            s.log_ns.append(message.log_time_ns)
            s.values.append(_position(obj.request[0].goal.target.point))
            continue
        s.header_ns.append(_stamp_ns(obj))
        s.log_ns.append(message.log_time_ns)
        if key == "tip":
            pose = obj.tip_pose if message.topic == topics.arm_state else obj.pose
            s.values.append(_position(pose.position))
        elif key == "tip_target":
            s.values.append(_position(obj.point))
        elif key == "tip_wrench":
            s.values.append(_position(obj.wrench.force) + _position(obj.wrench.torque))
        else:
            s.values.append(_pressures_in_order(obj))
    return series


def _one_clock(series: Sequence[TopicSeries]) -> bool:
    """Whether the header stamps of all series can serve as one time base: each series'
    stamps never go back, they are not all equal (unstamped messages carry 0), and together
    they span at most `_MAX_CLOCK_RATIO` times the receive-time span plus 1 s. A simulator
    may run faster or slower than real time, but stamps from two clocks (simulated time next
    to wall time) are decades apart."""
    headers = [h for s in series for h in s.header_ns]
    logs = [t for s in series for t in s.log_ns]
    if not headers or max(headers) == min(headers):
        return False
    if any(np.any(np.diff(np.asarray(s.header_ns, dtype=np.int64)) < 0) for s in series):
        return False
    return max(headers) - min(headers) <= _MAX_CLOCK_RATIO * (max(logs) - min(logs)) + 1_000_000_000


def time_axis(series: Sequence[TopicSeries]) -> tuple[list[np.ndarray], str]:
    """Times (s) of each series from a common origin, and which stamps were used: the
    header stamps when they form one clock (see `_one_clock`), else the receive times."""
    use_header = _one_clock(series)
    raw = [np.asarray(s.header_ns if use_header else s.log_ns, dtype=np.int64) for s in series]
    origin = min((int(r[0]) for r in raw if len(r)), default=0)
    return [(r - origin) / 1e9 for r in raw], ("header.stamp" if use_header else "receive time")


def backbone_frames(bag: BagReader, topic: str, times_s: np.ndarray) -> list[tuple[float, list[np.ndarray]]]:
    """`BACKBONE_FRAMES` instants of the arm_state topic, evenly spread: each (time_s, one
    (n_i, 3) node array per bellows)."""
    picks = np.unique(np.round(np.linspace(0, len(times_s) - 1, min(BACKBONE_FRAMES, len(times_s)))).astype(int))
    wanted = set(int(i) for i in picks)
    frames = []
    for index, (_, obj) in enumerate(bag.decoded([topic])):
        if index in wanted:
            nodes = np.array([_position(p) for p in obj.node_positions]).reshape(-1, 3)
            splits = np.cumsum(np.asarray(obj.node_counts, dtype=int))[:-1]
            frames.append((float(times_s[index]), np.split(nodes, splits)))
    return frames


def tip_period(time_s: np.ndarray, tip_xyz_m: np.ndarray) -> tuple[float | None, str, str]:
    """Dominant period (s) of the tip coordinate that moves most, that coordinate's name,
    and "" or why no period could be found.

    Samples sharing a time stamp (a paused simulator repeats its state) count once, the
    last of them.
    """
    spread = np.std(tip_xyz_m, axis=0)
    axis = int(np.argmax(spread))
    last_of_stamp = np.append(np.diff(time_s) > 0, True)
    try:
        return dominant_period_s(time_s[last_of_stamp], tip_xyz_m[last_of_stamp, axis]), "xyz"[axis], ""
    except BhaError as exc:
        return None, "xyz"[axis], str(exc)


def tracking_error(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray
                   ) -> np.ndarray:
    """Distance (m) from each tip sample to the latest target at or before it; NaN before
    the first target. Targets are held (a step setpoint) until the next one."""
    index = np.searchsorted(target_t, tip_t, side="right") - 1
    error = np.full(len(tip_t), np.nan)
    valid = index >= 0
    error[valid] = np.linalg.norm(tip_xyz[valid] - target_xyz[index[valid]], axis=1)
    return error


def _rounded(value: float | None, decimals: int) -> float | None:
    return None if value is None else round(float(value), decimals)


def _mm(value_m: float | None) -> float | None:
    """Metres as millimetres to 0.01 mm, for the summary."""
    return None if value_m is None else round(float(value_m) * 1e3, 2) + 0.0  # + 0.0: no -0.0


def _change_indices(values: np.ndarray, initial: np.ndarray | None = None) -> list[int]:
    """Indices of the messages that change the value (the first one always, unless it
    equals `initial`); repeats of the same value are one event."""
    previous = initial
    out = []
    for i, v in enumerate(values):
        if previous is None or not np.allclose(v, previous, equal_nan=True):
            out.append(i)
        previous = v
    return out


def forcing(series: dict[str, TopicSeries]) -> str:
    """What makes the run more than a free vibration ("" when nothing does): step targets,
    tip load changes or a set-point that changes."""
    reasons = []
    target, wrench, setpoint = (series.get(k) for k in ("tip_target", "tip_wrench", "pressure_setpoint"))
    if target is not None and target.values:
        reasons.append("step targets")
    if wrench is not None and wrench.values and _change_indices(np.asarray(wrench.values), np.zeros(6)):
        reasons.append("tip load changes")
    if setpoint is not None and len(_change_indices(np.asarray(setpoint.values))) > 1:
        reasons.append("set-point changes")
    return ", ".join(reasons)


def response_report(tip_t: np.ndarray, tip_xyz: np.ndarray, series: dict[str, TopicSeries],
                    t_of: dict[str, np.ndarray], tolerance_m: float = DEFAULT_TOLERANCE_M) -> dict:
    """Per step target and per tip load step, from its time to the next event (or the end of
    the record): summary entries "targets" and "tip_loads" (empty runs give none)."""
    target, wrench = series.get("tip_target"), series.get("tip_wrench")
    targets = [] if target is None or not target.values else [
        (float(t_of[target.topic][i]), np.asarray(target.values[i]))
        for i in _change_indices(np.asarray(target.values))]
    loads = [] if wrench is None or not wrench.values else [
        (float(t_of[wrench.topic][i]), np.asarray(wrench.values[i]))
        for i in _change_indices(np.asarray(wrench.values), np.zeros(6))]
    events = sorted([t for t, _ in targets] + [t for t, _ in loads])
    record_end = float(tip_t[-1]) + 1e-9

    def next_event(t: float) -> float:
        return min([e for e in events if e > t] + [record_end])

    report: dict = {}
    rows = []
    for t, xyz in targets:
        if np.count_nonzero((tip_t >= t) & (tip_t < next_event(t))) < 2:
            continue
        step = step_metrics(tip_t, tip_xyz, xyz, t, next_event(t), tolerance_m)
        rows.append({"at_s": _rounded(t, 3), "target_mm": [_mm(v) for v in xyz],
                     "hold_s": _rounded(next_event(t) - t, 3),
                     "step_mm": _mm(step.step_m), "settled_error_mm": _mm(step.settled_error_m),
                     f"time_to_{tolerance_m * 1e3:g}mm_s": _rounded(step.time_to_tolerance_s, 3),
                     "overshoot_mm": _mm(step.overshoot_m)})
    if rows:
        report["targets"] = rows
    rows = []
    for t, wrench_values in loads:
        if np.count_nonzero((tip_t >= t) & (tip_t < next_event(t))) < 2:
            continue
        held = [xyz for tt, xyz in targets if tt <= t]
        # With no target the tip should stay where the load found it.
        reference = held[-1] if held else tip_xyz[np.searchsorted(tip_t, t)]
        load = disturbance_metrics(tip_t, tip_xyz, reference, t, next_event(t), tolerance_m)
        rows.append({"at_s": _rounded(t, 3), "force_n": [_rounded(v, 3) for v in wrench_values[:3]],
                     "peak_deviation_mm": _mm(load.peak_deviation_m),
                     f"recovery_to_{tolerance_m * 1e3:g}mm_s": _rounded(load.recovery_time_s, 3),
                     "final_deviation_mm": _mm(load.final_deviation_m)})
    if rows:
        report["tip_loads"] = rows
    return report


def plot_pressures(measured: tuple[np.ndarray, np.ndarray] | None, setpoint: tuple[np.ndarray, np.ndarray] | None,
                   out_path: Path, title: str) -> Path:
    """Measured (solid) and commanded (dashed) gauge pressure of each bellows, bar, one
    panel per section. Each argument is (time_s (n,), pressures_pa (n, 6)) or None."""
    fig = Figure(figsize=(9.0, 6.0))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(2, 1, k + 1) for k in range(2)]
    colours = ["tab:blue", "tab:orange", "tab:green"]
    for channel, name in enumerate(BELLOWS_NAMES):
        ax = axes[0 if name.startswith("s1") else 1]
        colour = colours[channel % 3]
        for data, style, kind in ((measured, "-", "measured"), (setpoint, "--", "setpoint")):
            if data is not None and not np.all(np.isnan(data[1][:, channel])):
                ax.plot(data[0], data[1][:, channel] / 1e5, style, color=colour, linewidth=1.0,
                        label=f"{name} {kind}")
    for k, ax in enumerate(axes):
        ax.set_ylabel(f"section {k + 1} gauge pressure (bar)")
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="best", fontsize="x-small", ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=_DPI)
    return out_path


def plot_tracking(tip_t: np.ndarray, tip_xyz: np.ndarray, target_t: np.ndarray, target_xyz: np.ndarray,
                  error_m: np.ndarray, out_path: Path, title: str) -> Path:
    """Tip position against the held target per axis (mm), and the distance between them."""
    fig = Figure(figsize=(9.0, 7.0))
    FigureCanvasAgg(fig)
    axes = [fig.add_subplot(4, 1, k + 1) for k in range(4)]
    held_t = np.append(target_t, max(tip_t[-1], target_t[-1]))
    held = np.vstack([target_xyz, target_xyz[-1:]])
    for k, axis in enumerate("xyz"):
        axes[k].plot(tip_t, 1e3 * tip_xyz[:, k], label=f"tip {axis}")
        axes[k].step(held_t, 1e3 * held[:, k], where="post", linestyle="--", label=f"target {axis}")
        axes[k].set_ylabel(f"{axis} (mm)")
        axes[k].legend(loc="best", fontsize="x-small")
    axes[3].plot(tip_t, 1e3 * error_m, color="tab:red")
    axes[3].set_ylabel("|tip - target| (mm)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(out_path, dpi=_DPI)
    return out_path


def plot_bag(bag: BagReader, out_dir: str | Path, *, namespace: str | None = None) -> tuple[list[Path], list[str]]:
    """Write the figures and summary.json of an open bag into `out_dir` (created if missing).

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
    name = bag.path.name
    written: list[Path] = []
    notes: list[str] = []
    summary: dict = {
        "bag": str(bag.path),
        "duration_s": _rounded(bag.duration_ns / 1e9, 3),
        "message_counts": {t.name: t.message_count for t in sorted(bag.topics.values(), key=lambda t: t.name)},
        "time_source": time_source,
        "topics": {k: v for k, v in vars(topics).items() if v},
    }

    tip = series.get("tip")
    if tip is not None and len(tip.values) >= 2:
        tip_t, tip_xyz = t_of[tip.topic], np.asarray(tip.values)
        written.append(plot_tip_response(tip_t, tip_xyz, out / "tip_response.png",
                                         f"Tip response, {name}", tip.topic))
        forced = forcing(series)
        if forced:
            summary["dominant_period_s"] = None
            summary["dominant_period_note"] = f"not a free vibration ({forced}): no dominant period"
        else:
            period, axis, why = tip_period(tip_t, tip_xyz)
            summary["dominant_period_s"] = _rounded(period, 3)
            summary["dominant_period_axis"] = axis
            if why:
                summary["dominant_period_note"] = why
    else:
        notes.append("tip_response.png not drawn: no .../arm_state or .../tip_pose messages")
        summary["dominant_period_s"] = None

    if topics.arm_state and tip is not None and tip.topic == topics.arm_state and tip.values:
        frames = backbone_frames(bag, topics.arm_state, t_of[tip.topic])
        written.append(plot_backbones(frames, out / "backbone.png", f"Backbones, {name}"))
    else:
        notes.append("backbone.png not drawn: no .../arm_state (bha_msgs/msg/ArmState) messages")

    measured, setpoint = [(t_of[s.topic], np.asarray(s.values)) if s is not None and s.values else None
                          for s in (series.get("pressure"), series.get("pressure_setpoint"))]
    if measured is not None or setpoint is not None:
        written.append(plot_pressures(measured, setpoint, out / "pressures.png", f"Bellows pressures, {name}"))
    else:
        notes.append("pressures.png not drawn: no .../pressure or .../pressure_setpoint messages")

    target = series.get("tip_target")
    if target is not None and target.values and tip is not None and len(tip.values) >= 2:
        target_t, target_xyz = t_of[target.topic], np.asarray(target.values)
        error = tracking_error(t_of[tip.topic], np.asarray(tip.values), target_t, target_xyz)
        written.append(plot_tracking(t_of[tip.topic], np.asarray(tip.values), target_t, target_xyz, error,
                                     out / "tracking.png", f"Tip tracking, {name}"))
    if tip is not None and len(tip.values) >= 2:
        summary.update(response_report(t_of[tip.topic], np.asarray(tip.values), series, t_of))

    if notes:
        summary["notes"] = notes
    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    written.append(summary_path)
    return written, notes
