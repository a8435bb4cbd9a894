"""What is in a bag, as `ros2 bag info` shows it (and as a dict for scripts and tests)."""
from __future__ import annotations

from datetime import UTC, datetime

from bha_ros.bag.reader import BagReader


def bag_info(bag: BagReader) -> dict:
    """Summary of an open bag: files, size, times (ns), counts and topics.

    When the bag was read with recover=True, "recovery" says for each MCAP file whether it
    was complete and, if not, why reading stopped.
    """
    files = bag.storage_files
    info = {
        "path": str(bag.path),
        "files": [f.name for f in files],
        "size_bytes": sum(f.stat().st_size for f in files if f.exists()),
        "storage_identifier": bag.storage_identifier,
        "ros_distro": bag.ros_distro,
        "start_time_ns": bag.start_time_ns,
        "end_time_ns": bag.end_time_ns,
        "duration_s": bag.duration_ns / 1e9,
        "message_count": bag.message_count,
        "topics": [
            {
                "name": t.name,
                "type": t.msgtype,
                "message_count": t.message_count,
                "serialization_format": t.serialization_format,
                "type_description_hash": t.type_hash,
            }
            for t in sorted(bag.topics.values(), key=lambda t: t.name)
        ],
    }
    if bag.recovery is not None:
        info["recovery"] = [
            {"file": name, "complete": done, "size_bytes": size, "stopped": why}
            for name, done, size, why in bag.recovery.files
        ]
    return info


def _size(n_bytes: int) -> str:
    value = float(n_bytes)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.1f} {unit}" if unit != "B" else f"{n_bytes} B"
        value /= 1024
    return f"{n_bytes} B"


def _time(ns: int) -> str:
    stamp = datetime.fromtimestamp(ns / 1e9, tz=UTC)
    return f"{stamp:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} UTC ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})"


def format_info(info: dict) -> str:
    """`bag_info`'s dict as text laid out like `ros2 bag info`."""
    lines = [
        f"Files:             {', '.join(info['files'])}",
        f"Bag size:          {_size(info['size_bytes'])}",
        f"Storage id:        {info['storage_identifier']}",
        f"ROS Distro:        {info['ros_distro'] or 'unknown'}",
        f"Duration:          {info['duration_s']:.9f}s",
    ]
    if info["message_count"]:
        lines.append(f"Start:             {_time(info['start_time_ns'])}")
        lines.append(f"End:               {_time(info['end_time_ns'])}")
    lines.append(f"Messages:          {info['message_count']}")
    topics = info["topics"]
    width = max((len(t["name"]) for t in topics), default=0)
    for i, t in enumerate(topics):
        label = "Topic information: " if i == 0 else " " * 19
        lines.append(
            f"{label}Topic: {t['name']:<{width}} | Type: {t['type']} | Count: {t['message_count']} | "
            f"Serialization Format: {t['serialization_format']}"
        )
    if not topics:
        lines.append("Topic information: (none)")
    for rec in info.get("recovery", []):
        state = "complete" if rec["complete"] else f"incomplete, read up to its last whole chunk ({rec['stopped']})"
        lines.append(f"Recovered:         {rec['file']}: {state}")
    return "\n".join(lines)
