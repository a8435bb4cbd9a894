"""rosbag2's metadata.yaml, format version 9 (Jazzy, Kilted), for one MCAP storage file.

Field names and layout follow rosbag2_storage's YAML encoding: a top-level
`rosbag2_bagfile_information` mapping; times as {nanoseconds} / {nanoseconds_since_epoch};
per topic a `topic_metadata` (name, type, serialization_format, offered_qos_profiles as a list,
type_description_hash) with its `message_count`; one `files` entry per storage file.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from bha_ros.bag.qos import Qos, qos_to_metadata

METADATA_VERSION = 9
METADATA_FILENAME = "metadata.yaml"
ROS_DISTRO = "kilted"


@dataclass
class TopicSummary:
    """One topic of a bag.

    Attributes:
        name: topic name, e.g. "/bha/arm_state".
        msgtype: message type, "pkg/msg/Name".
        message_count: messages stored on the topic.
        offered_qos: QoS offered by each publisher seen when recording.
        type_hash: RIHS01 hash of the message type ("" when unknown).
        serialization_format: always "cdr" for ROS 2.
    """

    name: str
    msgtype: str
    message_count: int = 0
    offered_qos: list[Qos] = field(default_factory=list)
    type_hash: str = ""
    serialization_format: str = "cdr"


def bagfile_information(
    storage_file: str,
    topics: Sequence[TopicSummary],
    start_time_ns: int,
    end_time_ns: int,
    *,
    custom_data: dict[str, str] | None = None,
) -> dict:
    """The `rosbag2_bagfile_information` mapping (without that key) for one storage file.

    Args:
        storage_file: the MCAP file's name, relative to the bag directory.
        topics: every topic, in the order they were added.
        start_time_ns, end_time_ns: log time of the first and last message, ns since the epoch
            (both 0 for an empty bag).
        custom_data: free string pairs stored with the bag (None: no entries).
    """
    count = sum(t.message_count for t in topics)
    start = start_time_ns if count else 0
    duration = max(0, end_time_ns - start_time_ns) if count else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.msgtype,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": qos_to_metadata(t.offered_qos),
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [storage_file],
        "files": [
            {
                "path": storage_file,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }


def dump_information(info: dict) -> str:
    """YAML text of a bagfile information mapping (as embedded in the MCAP's "rosbag2"
    metadata record)."""
    return yaml.safe_dump(info, default_flow_style=False, sort_keys=False)


def write_metadata_file(bag_dir: Path, info: dict) -> Path:
    """Write `bag_dir/metadata.yaml` atomically (a reader never sees half a file)."""
    target = bag_dir / METADATA_FILENAME
    tmp = target.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False,
                                      sort_keys=False), encoding="utf-8")
        os.replace(tmp, target)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
    return target
