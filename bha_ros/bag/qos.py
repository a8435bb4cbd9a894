"""QoS profiles as rosbag2 stores them: the offer of each publisher of a topic, so that
`ros2 bag play` can offer the same again.

rosbag2's metadata version 9 writes each profile as a mapping with the policies as lowercase
names ("keep_last", "reliable", "volatile", "automatic") and durations as {sec, nsec}; the MCAP
channel carries the same list as one YAML string under the key "offered_qos_profiles".
"""
from __future__ import annotations

from collections.abc import Sequence
from enum import Enum
from typing import TypeVar

import yaml
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import dump_qos_v9, parse_qos

from bha_ros.bag.errors import BagError

# rmw's "infinite" duration, which rosbag2 writes for an unset deadline / lifespan / lease.
INFINITE_NS = 0x7FFF_FFFF_FFFF_FFFF

__all__ = ["INFINITE_NS", "Qos", "qos_profile", "qos_to_metadata", "qos_to_channel_string", "qos_from_channel_string"]


E = TypeVar("E", bound=Enum)


def _choice(enum: type[E], field: str, value: str) -> E:
    try:
        return enum.__members__[value.upper()]
    except KeyError:
        allowed = ", ".join(name.lower() for name in enum.__members__ if name != "UNKNOWN")
        raise BagError(f"QoS {field} {value!r} is not one of: {allowed}") from None


def _duration(field: str, ns: int) -> QosTime:
    if ns < 0:
        raise BagError(f"QoS {field} must be >= 0 ns, got {ns}")
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def qos_profile(
    *,
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
    deadline_ns: int = INFINITE_NS,
    lifespan_ns: int = INFINITE_NS,
    liveliness: str = "automatic",
    liveliness_lease_duration_ns: int = INFINITE_NS,
    avoid_ros_namespace_conventions: bool = False,
) -> Qos:
    """One publisher's offered QoS, policies named as in rclpy / rmw (case-insensitive).

    The defaults are rclpy's default publisher profile (reliable, volatile, keep_last 10).

    Raises:
        BagError: a policy name that rmw does not have, a negative depth or duration.
    """
    if depth < 0:
        raise BagError(f"QoS depth must be >= 0, got {depth}")
    return Qos(
        history=_choice(QosHistory, "history", history),
        depth=int(depth),
        reliability=_choice(QosReliability, "reliability", reliability),
        durability=_choice(QosDurability, "durability", durability),
        deadline=_duration("deadline", deadline_ns),
        lifespan=_duration("lifespan", lifespan_ns),
        liveliness=_choice(QosLiveliness, "liveliness", liveliness),
        liveliness_lease_duration=_duration("liveliness lease duration", liveliness_lease_duration_ns),
        avoid_ros_namespace_conventions=bool(avoid_ros_namespace_conventions),
    )


def qos_to_metadata(profiles: Sequence[Qos]) -> list[dict]:
    """The profiles as metadata.yaml (version 9) lists them under offered_qos_profiles."""
    return [dict(item) for item in dump_qos_v9(list(profiles))]


def qos_to_channel_string(profiles: Sequence[Qos]) -> str:
    """The profiles as the YAML string of an MCAP channel's "offered_qos_profiles" entry."""
    return yaml.safe_dump(qos_to_metadata(profiles), default_flow_style=False, sort_keys=False)


def qos_from_channel_string(text: str) -> list[Qos]:
    """Parse an "offered_qos_profiles" string (rosbag2 metadata version 8 or 9 style)."""
    try:
        return parse_qos(text)
    except (ReaderError, KeyError, TypeError, ValueError, AttributeError) as exc:
        raise BagError(f"unreadable offered_qos_profiles in the bag: {exc}") from None
