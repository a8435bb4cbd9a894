"""What identification reads from a bag: pressures, set-points, tip positions or bellows
lengths, each as a time series on its header stamps (s).

Topics (under the namespace, default /bha): `pressure` (measured, bha_msgs/BellowsPressures),
`pressure_setpoint` (what was asked), `sim/pressure_command` (what the gateway sent to the
simulator; optional), and either a PoseStamped tip topic (`tip_pose`, or motion capture
given by --pose-topic, positions in the arm's base frame) or `arm_state` for the bellows
lengths. A message's time is its header stamp, or its receive time when the stamp is zero.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bha_ros.bag import BagReader
from bha_ros.channels import bellows_values
from bha_ros.command.validate import Rejection, validate_setpoint
from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES
from bha_ros.units import HARDWARE_MAX_PRESSURE_PA

MEASURES = ("tip", "lengths")


@dataclass(frozen=True)
class Series:
    """Samples at strictly increasing times_s (n,), values (n, k)."""

    times_s: np.ndarray
    values: np.ndarray

    def between(self, start_s: float, end_s: float) -> np.ndarray:
        """Values with start_s <= t < end_s."""
        return self.values[(self.times_s >= start_s) & (self.times_s < end_s)]

    def sample(self, times_s: np.ndarray) -> np.ndarray:
        """Linear interpolation at `times_s` (held at the ends)."""
        return np.column_stack([np.interp(times_s, self.times_s, v) for v in self.values.T])


@dataclass(frozen=True)
class Recording:
    """The series one bag holds; `measured` is tip positions (m, (n, 3)) or bellows lengths
    (m, (n, 6)), named by `measure`; `command` is None if the bag has no gateway output."""

    bag: Path
    pressure: Series
    setpoint: Series
    command: Series | None
    measured: Series
    measure: str


def _stamp_s(msg, log_time_ns: int) -> float:
    stamp = msg.header.stamp
    ns = int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)
    return (ns if ns else log_time_ns) * 1e-9


def _series(times: list[float], values: list, what: str, bag: Path) -> Series:
    if len(times) < 2:
        raise BhaError(f"bag {bag}: only {len(times)} message(s) of {what}; identification needs a recording")
    t = np.asarray(times)
    v = np.asarray(values, dtype=float).reshape(len(t), -1)
    order = np.argsort(t, kind="stable")
    t, v = t[order], v[order]
    keep = np.concatenate([[True], np.diff(t) > 0])  # a repeated stamp (frozen arm) adds nothing
    return Series(t[keep], v[keep])


def _in_channel_order(names: list[str], values: list[float], topic: str) -> list[float]:
    """Measured pressures in BELLOWS_NAMES order (a sensor may read slightly below 0); the
    rotation and gripper channels, where a message has them, are left out."""
    try:
        return [float(v) for v in bellows_values(names, values)]
    except ValueError as exc:
        raise BhaError(f"{topic}: a message has {exc}") from None


def read_recording(bag: str | Path, *, namespace: str = "bha", measure: str = "tip",
                   pose_topic: str | None = None) -> Recording:
    """Read the identification series from `bag`.

    Raises:
        BhaError: the bag is unreadable or lacks a needed topic (one line: which topic,
            what it holds, what to do).
    """
    if measure not in MEASURES:
        raise BhaError(f"--measure {measure!r} not allowed; allowed: {', '.join(MEASURES)}")
    path = Path(bag)
    ns = "/" + namespace.strip("/")
    topics = {"pressure": f"{ns}/pressure", "setpoint": f"{ns}/pressure_setpoint",
              "command": f"{ns}/sim/pressure_command",
              "measured": (pose_topic or f"{ns}/tip_pose") if measure == "tip" else f"{ns}/arm_state"}
    what = {"pressure": "measured bellows pressures (bha_msgs/msg/BellowsPressures)",
            "setpoint": "pressure set-points (bha_msgs/msg/BellowsPressures)",
            "measured": ("tip poses (geometry_msgs/msg/PoseStamped; name a motion-capture topic with "
                         "--pose-topic)" if measure == "tip" else "bellows lengths (bha_msgs/msg/ArmState)")}
    with BagReader(path) as reader:
        missing = [k for k in what if topics[k] not in reader.topics]
        if missing:
            have = ", ".join(sorted(reader.topics)) or "none"
            needed = "; ".join(f"{topics[k]} ({what[k]})" for k in missing)
            raise BhaError(f"bag {path} lacks {needed}; its topics: {have}")
        wanted = [topics[k] for k in ("pressure", "setpoint", "measured")]
        if topics["command"] in reader.topics:
            wanted.append(topics["command"])
        data: dict[str, tuple[list, list]] = {k: ([], []) for k in topics}
        by_topic = {topics[k]: k for k in topics}
        current: dict[str, np.ndarray] = {}  # the last set-point and command in force, all channels
        for message, msg in reader.decoded(wanted):
            key = by_topic[message.topic]
            t = _stamp_s(msg, message.log_time_ns)
            if key == "measured":
                if measure == "tip":
                    pos = msg.pose.position
                    value: list[float] | np.ndarray = [pos.x, pos.y, pos.z]
                else:
                    value = list(msg.bellows_lengths)
            elif key == "pressure":
                value = _in_channel_order(list(msg.names), list(msg.pressures), message.topic)
            else:
                # As the gateway takes them: channels a set-point does not give keep their value.
                checked = validate_setpoint(list(msg.names), list(msg.pressures), CHANNEL_NAMES,
                                            HARDWARE_MAX_PRESSURE_PA, current.get(key))
                if isinstance(checked, Rejection):
                    continue  # the gateway refused it as well
                current[key] = checked
                value = checked[:len(BELLOWS_NAMES)]
            data[key][0].append(t)
            data[key][1].append(value)
    command = _series(*data["command"], "gateway commands", path) if data["command"][0] else None
    return Recording(path, _series(*data["pressure"], topics["pressure"], path),
                     _series(*data["setpoint"], topics["setpoint"], path), command,
                     _series(*data["measured"], topics["measured"], path), measure)
