"""The bha topics of a bag read into time series (SI units), and their common time axis.

Time axis: the messages' header stamps when they form one clock (the simulator stamps with
simulated time, so periods are the model's even when it ran slower than real time), else
the receive times; in seconds from the earliest message used.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bha_ros.analysis.bag_topics import BagTopics
from bha_ros.bag.reader import BagReader
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES

# Number of instants drawn in backbone.png, evenly spread over the recording.
BACKBONE_FRAMES = 6
# Largest ratio of header-stamp span to receive-time span still taken as one clock.
_MAX_CLOCK_RATIO = 100


@dataclass
class TopicSeries:
    """Samples of one topic: stamps (header ns, receive ns) and per-message values."""

    topic: str
    header_ns: list[int] = field(default_factory=list)
    log_ns: list[int] = field(default_factory=list)
    values: list = field(default_factory=list)


def _stamp_ns(obj: Any) -> int:
    return int(obj.header.stamp.sec) * 1_000_000_000 + int(obj.header.stamp.nanosec)


_REQUEST_RECEIVED = 1  # service_msgs/ServiceEventInfo: the server's copy of a goal request


def _position(p: Any) -> tuple[float, float, float]:
    return (float(p.x), float(p.y), float(p.z))


def _pressures_in_order(obj: Any) -> np.ndarray:
    """(8,) gauge pressures, Pa, in CHANNEL_NAMES order (the six bellows, rotation, gripper),
    NaN for a channel the message does not give; without names 6 values are the bellows and
    8 all channels, as the gateway reads them."""
    values = np.asarray(obj.pressures, dtype=float)
    names = list(obj.names) if len(obj.names) else list((BELLOWS_NAMES if len(values) <= 6 else CHANNEL_NAMES)
                                                         [: len(values)])
    out = np.full(len(CHANNEL_NAMES), np.nan)
    for name, value in zip(names, values):
        if name in CHANNEL_NAMES:
            out[CHANNEL_NAMES.index(name)] = value
    return out


def held(values: np.ndarray) -> np.ndarray:
    """Set-points (n, channels) with each channel a set-point does not give (NaN) at the one
    in force before it (the gateway keeps it), NaN until the channel's first value."""
    out = np.array(values, dtype=float)
    for k in range(1, len(out)):
        missing = np.isnan(out[k])
        out[k, missing] = out[k - 1, missing]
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
    (n_i, 3) node array per bellows, m)."""
    picks = np.unique(np.round(np.linspace(0, len(times_s) - 1, min(BACKBONE_FRAMES, len(times_s)))).astype(int))
    wanted = set(int(i) for i in picks)
    frames = []
    for index, (_, obj) in enumerate(bag.decoded([topic])):
        if index in wanted:
            nodes = np.array([_position(p) for p in obj.node_positions]).reshape(-1, 3)
            splits = np.cumsum(np.asarray(obj.node_counts, dtype=int))[:-1]
            frames.append((float(times_s[index]), np.split(nodes, splits)))
    return frames
