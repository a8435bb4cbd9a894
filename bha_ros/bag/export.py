"""One topic of a bag as a CSV table: one row per message, one column per numeric field.

Nested fields are joined with dots, array elements get their index in brackets
(`node_positions[3].x`, `pressures[0]`); strings are left out (they are not numbers).
Messages whose arrays are longer than others' just fill more columns; missing cells are empty.
The first two columns are the receive time: `log_time_ns` (ns since the epoch) and `time_s`
(s since the bag's first message).
"""
from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from bha_ros.bag.errors import BagError
from bha_ros.bag.reader import BagReader


def flatten_numeric(obj: object, prefix: str = "") -> Iterator[tuple[str, float | int]]:
    """(column name, value) for every numeric leaf of a deserialized message."""
    if isinstance(obj, (bool, np.bool_)):
        yield prefix, int(obj)
    elif isinstance(obj, (int, float, np.integer, np.floating)):
        yield prefix, obj.item() if isinstance(obj, np.generic) else obj
    elif isinstance(obj, np.ndarray):
        for index, value in enumerate(obj.reshape(-1)):
            yield from flatten_numeric(value, f"{prefix}[{index}]")
    elif isinstance(obj, (list, tuple)):
        for index, value in enumerate(obj):
            yield from flatten_numeric(value, f"{prefix}[{index}]")
    elif hasattr(obj, "__dataclass_fields__"):
        for name in obj.__dataclass_fields__:
            if name == "__msgtype__":
                continue
            yield from flatten_numeric(getattr(obj, name), f"{prefix}.{name}" if prefix else name)
    # str / bytes: not numeric, not exported


def export_csv(bag: BagReader, topic: str, out_path: str | Path, *, overwrite: bool = False) -> int:
    """Write every message on `topic` of an open bag to a CSV file.

    Returns:
        The number of rows written.

    Raises:
        BagError: unknown topic (the message lists the bag's topics), the output exists
            and `overwrite` is False, or it cannot be written.
    """
    bag.topic(topic)
    out_path = Path(out_path)
    if out_path.exists() and not overwrite:
        raise BagError(f"{out_path} exists already; pass --force to replace it")
    # Two passes keep memory flat: the first finds every column (array lengths may vary).
    columns: dict[str, None] = {}
    for _, obj in bag.decoded([topic]):
        for name, _ in flatten_numeric(obj):
            columns.setdefault(name, None)
    start_ns = bag.start_time_ns
    rows = 0
    try:
        stream = out_path.open("w", newline="", encoding="utf-8")
    except OSError as exc:
        raise BagError(f"cannot write {out_path}: {exc.strerror}") from None
    with stream:
        writer = csv.writer(stream)
        writer.writerow(["log_time_ns", "time_s", *columns])
        for message, obj in bag.decoded([topic]):
            values = dict(flatten_numeric(obj))
            writer.writerow(
                [message.log_time_ns, repr((message.log_time_ns - start_ns) / 1e9)]
                + [repr(values[c]) if c in values else "" for c in columns]
            )
            rows += 1
    return rows
