"""Message types for serializing and reading bags: ROS 2 Kilted's standard types plus
bha_msgs, parsed from the package's .msg files (no rclpy, no generated Python code).

The message definition text embedded in a bag and the RIHS01 type hash both come from
rosbags' typestore, so they match what rosbag2 writes for the same types.
"""
from __future__ import annotations

from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from bha_ros.bag.errors import BagError

BHA_MSGS_PACKAGE = "bha_msgs"
# The separator rosbag2 puts between the definitions of dependent types in a ros2idl schema.
_IDL_SEPARATOR = "=" * 80 + "\n"


def bha_msgs_dir() -> Path:
    """Directory holding bha_msgs' .msg files: the installed share/bha_msgs/msg when the ament
    index knows the package, else msg_defs/bha_msgs/msg in this repository.

    Raises:
        BagError: neither place holds the .msg files.
    """
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        pass  # no ament index (plain pip install): the repository copy is the only source
    else:
        try:
            candidates.append(Path(get_package_share_directory(BHA_MSGS_PACKAGE)) / "msg")
        except PackageNotFoundError:
            pass
    candidates.append(Path(__file__).resolve().parents[2] / "msg_defs" / BHA_MSGS_PACKAGE / "msg")
    for directory in candidates:
        if any(directory.glob("*.msg")):
            return directory
    raise BagError(
        "cannot find the bha_msgs .msg files; looked in "
        + ", ".join(str(d) for d in candidates)
        + " (source install/setup.bash or run from the repository)"
    )


@lru_cache(maxsize=1)
def default_typestore() -> Typestore:
    """A typestore with every ROS 2 Kilted standard message and every bha_msgs message.

    Built once per process and shared; `message_definition` adds to it the types it loads
    from the ament index (types are only ever added, never changed).
    """
    store = get_typestore(Stores.ROS2_KILTED)
    store.register(bha_msgs_types())
    return store


@lru_cache(maxsize=1)
def bha_msgs_types() -> dict:
    """Parse trees of every bha_msgs message, keyed by "bha_msgs/msg/Name" (read-only)."""
    types: dict = {}
    for path in sorted(bha_msgs_dir().glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(encoding="utf-8"), f"{BHA_MSGS_PACKAGE}/msg/{path.stem}"))
    return types


def message_definition(store: Typestore, msgtype: str) -> tuple[str, str]:
    """The ros2msg definition text of `msgtype` with its dependent types appended in
    rosbag2's "=====\\nMSG: pkg/msg/Name" layout, and its RIHS01 type hash.

    A type the store lacks is looked up, with the types it uses, as a .msg file in the
    ament index (share/<pkg>/msg/<Name>.msg, as rosbag2 does) and registered in `store`.

    Raises:
        BagError: the type (or one it uses) is neither in the store nor in the ament index.
    """
    if msgtype not in store.fielddefs:
        store.register(_types_from_ament_index(store, msgtype))
    text, _ = store.generate_msgdef(msgtype, ros_version=2)
    return text, store.hash_rihs01(msgtype)


def _types_from_ament_index(store: Typestore, msgtype: str) -> dict:
    """Parse trees of `msgtype` and every type it uses that `store` lacks, from the .msg
    files of the packages in the ament index."""
    found: dict = {}
    pending = [msgtype]
    while pending:
        name = pending.pop()
        if name in store.fielddefs or name in found:
            continue
        found.update(get_types_from_msg(_msg_file(name, msgtype).read_text(encoding="utf-8"), name))
        pending.extend(_used_types(found[name][1]))
    return found


def _msg_file(name: str, requested: str) -> Path:
    unknown = BagError(
        f"unknown message type {name!r}" + (f" (used by {requested})" if name != requested else "")
        + ": not a ROS 2 Kilted standard type, not in bha_msgs, and no .msg file for it in the "
        "ament index (source the install/setup.bash of the workspace that provides it)"
    )
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        raise unknown from None
    package, _, short = name.partition("/msg/")
    try:
        path = Path(get_package_share_directory(package)) / "msg" / f"{short}.msg"
    except (PackageNotFoundError, ValueError):
        raise unknown from None
    if not short or not path.is_file():
        raise unknown
    return path


def _used_types(fields: list) -> Iterable[str]:
    """Names of the message types referenced by a parse tree's fields (also inside arrays)."""
    for _, (kind, payload) in fields:
        while kind in (Nodetype.ARRAY, Nodetype.SEQUENCE):
            (kind, payload), _ = payload
        if kind == Nodetype.NAME:
            yield payload


def typestore_with(definitions: Iterable[tuple[str, str, str]]) -> Typestore:
    """A typestore that can deserialize every type in `definitions`, each given as
    (msgtype, schema encoding "ros2msg" or "ros2idl", definition text) as embedded in a bag.

    Types the bag defines take precedence over the defaults, so a bag recorded with a newer
    or older message definition is read with its own; types it does not define come from
    `default_typestore()`.

    Raises:
        BagError: an embedded definition cannot be parsed.
    """
    types: dict = {}
    for msgtype, encoding, text in definitions:
        try:
            if encoding == "ros2msg":
                types.update(get_types_from_msg(text, msgtype))
            elif encoding == "ros2idl":
                parts = text.split(_IDL_SEPARATOR)[1:] if text.startswith(_IDL_SEPARATOR + "IDL: ") else [text]
                for part in parts:
                    types.update(get_types_from_idl(part.split("\n", 1)[1] if part.startswith("IDL: ") else part))
        except TypesysError as exc:
            raise BagError(f"cannot parse the message definition of {msgtype!r} stored in the bag: {exc}") from None
    defaults = default_typestore().fielddefs
    bha_defaults = {name: fields for name, fields in bha_msgs_types().items() if name not in types}
    store = get_typestore(Stores.ROS2_KILTED)
    try:
        store.register({**bha_defaults, **types})
        return store
    except TypesysError:
        pass  # the bag redefines a standard type: build the store from the bag's definitions up
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    store.register({name: fields for name, fields in defaults.items() if name not in store.fielddefs})
    return store
