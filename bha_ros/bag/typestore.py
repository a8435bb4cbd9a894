"""Message types for serializing and reading bags: ROS 2 Kilted's standard types plus the
project's message packages (bha_msgs, and the stand-ins control_msgs and robotino_msgs built
from msg_defs/), parsed from their .msg and .action files (no rclpy, no generated Python code).

The message definition text embedded in a bag and the RIHS01 type hash both come from
rosbags' typestore, so they match what rosbag2 writes for the same types.
"""
from __future__ import annotations

import json
import re
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, TypesysError, get_types_from_idl, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from bha_ros.bag.errors import BagError

BHA_MSGS_PACKAGE = "bha_msgs"
# The message packages this repository builds (msg_defs/) beyond the Kilted standard set
# (tf2_msgs is a standard type there): every type they define can be recorded and read.
PROJECT_PACKAGES = (BHA_MSGS_PACKAGE, "control_msgs", "robotino_msgs")
# The separator rosbag2 puts between the definitions of dependent types in a ros2idl schema.
_IDL_SEPARATOR = "=" * 80 + "\n"


def package_dir(package: str = BHA_MSGS_PACKAGE) -> Path:
    """Share directory of one of PROJECT_PACKAGES (holding msg/ and, if any, action/): the
    installed share/<package> when the ament index knows the package, else msg_defs/<package>
    in this repository.

    Raises:
        BagError: neither place holds its definitions.
    """
    candidates: list[Path] = []
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        pass  # no ament index (plain pip install): the repository copy is the only source
    else:
        try:
            candidates.append(Path(get_package_share_directory(package)))
        except PackageNotFoundError:
            pass
    candidates.append(Path(__file__).resolve().parents[2] / "msg_defs" / package)
    for directory in candidates:
        if any(directory.glob("msg/*.msg")) or any(directory.glob("msg/*.idl")) \
                or any(directory.glob("action/*.action")):
            return directory
    raise BagError(
        f"cannot find the {package} .msg files; looked in "
        + ", ".join(str(d) for d in candidates)
        + " (source install/setup.bash or run from the repository)"
    )


def bha_msgs_dir() -> Path:
    """Directory holding bha_msgs' .msg files (see package_dir)."""
    return package_dir(BHA_MSGS_PACKAGE) / "msg"


@lru_cache(maxsize=1)
def default_typestore() -> Typestore:
    """A typestore with every ROS 2 Kilted standard message, every message of the project's
    packages and the topic types of their actions (bha_msgs_types).

    Built once per process and shared; `message_definition` adds to it the types it loads
    from the ament index (types are only ever added, never changed).
    """
    store = get_typestore(Stores.ROS2_KILTED)
    store.register(bha_msgs_types())
    return store


@lru_cache(maxsize=1)
def bha_msgs_types() -> dict:
    """Parse trees of every message of PROJECT_PACKAGES ("pkg/msg/Name") and of the types
    every action of theirs puts on the graph ("pkg/action/Name_...", see action_types), e.g.
    bha_msgs' MoveTip and Rotate, control_msgs' GripperCommand; read-only."""
    types: dict = {}
    for package in PROJECT_PACKAGES:
        share = package_dir(package)
        for path in sorted(share.glob("msg/*.msg")):
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), f"{package}/msg/{path.stem}"))
        # A type whose field names .msg cannot spell (the vendor's camelCase: pressureSensor)
        # is defined in IDL only.
        for path in sorted(share.glob("msg/*.idl")):
            if not path.with_suffix(".msg").exists():
                # rosbags' IDL grammar has no preprocessor: the #include lines (types it
                # resolves by their full names) and comments are dropped
                text = "\n".join(line for line in path.read_text(encoding="utf-8").splitlines()
                                 if not line.lstrip().startswith(("//", "#")))
                types.update(get_types_from_idl(text))
        for path in sorted(share.glob("action/*.action")):
            types.update(action_types(path.read_text(encoding="utf-8"), f"{package}/action/{path.stem}"))
    types.update(_CANCEL_GOAL_TYPES)
    return types


# What rosidl derives from an action X (the same fields as its generated X_* types): the
# messages of its topics (_action/feedback; _action/status is action_msgs/GoalStatusArray,
# a standard type) and the requests, responses and introspection events of its services.
_ACTION_DERIVED = {
    "SendGoal_Request": "unique_identifier_msgs/UUID goal_id\n{X}_Goal goal\n",
    "SendGoal_Response": "bool accepted\nbuiltin_interfaces/Time stamp\n",
    "GetResult_Request": "unique_identifier_msgs/UUID goal_id\n",
    "GetResult_Response": "int8 status\n{X}_Result result\n",
    "FeedbackMessage": "unique_identifier_msgs/UUID goal_id\n{X}_Feedback feedback\n",
    "SendGoal_Event": "service_msgs/ServiceEventInfo info\n{X}_SendGoal_Request[<=1] request\n"
                      "{X}_SendGoal_Response[<=1] response\n",
    "GetResult_Event": "service_msgs/ServiceEventInfo info\n{X}_GetResult_Request[<=1] request\n"
                       "{X}_GetResult_Response[<=1] response\n",
}
# Every action's cancel_goal service is action_msgs/srv/CancelGoal, whose types the Kilted
# typestore lacks (it holds messages only); its event is on _action/cancel_goal/_service_event.
# Written as parse trees: rosbags' .msg parser files every type under pkg/msg or pkg/action.
_GOAL_INFO = (Nodetype.NAME, "action_msgs/msg/GoalInfo")
_CANCEL_GOAL_TYPES = {
    "action_msgs/srv/CancelGoal_Request": ([], [("goal_info", _GOAL_INFO)]),
    "action_msgs/srv/CancelGoal_Response": (
        [("ERROR_NONE", "int8", 0), ("ERROR_REJECTED", "int8", 1), ("ERROR_UNKNOWN_GOAL_ID", "int8", 2),
         ("ERROR_GOAL_TERMINATED", "int8", 3)],
        [("return_code", (Nodetype.BASE, ("int8", 0))), ("goals_canceling", (Nodetype.SEQUENCE, (_GOAL_INFO, 0)))]),
    "action_msgs/srv/CancelGoal_Event": ([], [
        ("info", (Nodetype.NAME, "service_msgs/msg/ServiceEventInfo")),
        ("request", (Nodetype.SEQUENCE, ((Nodetype.NAME, "action_msgs/srv/CancelGoal_Request"), 1))),
        ("response", (Nodetype.SEQUENCE, ((Nodetype.NAME, "action_msgs/srv/CancelGoal_Response"), 1)))]),
}


def action_types(text: str, action: str) -> dict:
    """Parse trees of the types rosidl generates for the action `action` ("pkg/action/X")
    from its .action text: X_Goal, X_Result, X_Feedback and the X_* of _ACTION_DERIVED.

    Raises:
        BagError: the text is not three sections separated by "---" lines.
    """
    sections = re.split(r"^---[ \t]*$", text, flags=re.MULTILINE)
    if len(sections) != 3:
        raise BagError(f"{action}: an .action file has three sections (goal, result, feedback) separated "
                       f"by '---' lines, this one has {len(sections)}")
    short = action.rsplit("/", 1)[-1]
    types: dict = {}
    for part, section in zip(("Goal", "Result", "Feedback"), sections):
        types.update(get_types_from_msg(section, f"{action}_{part}"))
    for suffix, fields in _ACTION_DERIVED.items():
        types.update(get_types_from_msg(fields.format(X=short), f"{action}_{suffix}"))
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
    return _definition_text(store, msgtype), _rosidl_hash(msgtype) or store.hash_rihs01(msgtype)


def _rosidl_hash(msgtype: str) -> str | None:
    """The RIHS01 hash rosidl wrote for an action's or a service's type (pkg/action/X_...,
    pkg/srv/X_...) into the installed X.json, or None when there is none. For these types
    rosbags' own hash can differ: it hashes `char` (in service_msgs/ServiceEventInfo, part
    of every introspection event) as char where rosidl hashes uint8."""
    package, kind, short = msgtype.split("/")
    if kind not in ("action", "srv"):
        return None
    folders = []
    if package in PROJECT_PACKAGES:
        folders.append(package_dir(package) / kind)
    else:
        try:
            from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

            folders.append(Path(get_package_share_directory(package)) / kind)
        except (ImportError, PackageNotFoundError, ValueError, OSError):
            return None
    for folder in folders:
        generated = folder / f"{short.split('_', 1)[0]}.json"
        if generated.is_file():
            hashes = json.loads(generated.read_text(encoding="utf-8")).get("type_hashes", [])
            found = {h["type_name"]: h["hash_string"] for h in hashes}
            if msgtype in found:
                return found[msgtype]
    return None


def _definition_text(store: Typestore, msgtype: str) -> str:
    """rosbag2's ros2msg text of `msgtype`: its fields, then each type it uses (depth first,
    once) under "MSG: pkg/Name". As rosbags' own generate_msgdef, but that one takes only
    pkg/msg types: an action's (pkg/action/X_Goal, ...) and a service's (pkg/srv/...) are
    written as pkg/Name too, the only form .msg parsers (rosidl's, mcap_ros2's, Foxglove's)
    read; the bag's schema name keeps the full type name."""
    order: list[str] = []

    def visit(name: str) -> None:
        for _, desc in store.fielddefs[name][1]:
            kind, payload, _ = _element(desc)
            if kind == Nodetype.NAME and payload not in order:
                order.append(payload)
                visit(payload)

    visit(msgtype)
    parts = [_fields_text(store, msgtype)]
    parts += [f"{_IDL_SEPARATOR}MSG: {_written_name(name)}\n{_fields_text(store, name)}" for name in order]
    return "".join(parts)


def _written_name(name: str) -> str:
    package, _, short = name.split("/")
    return f"{package}/{short}"


def _fields_text(store: Typestore, name: str) -> str:
    """One type's constants and fields as .msg text (as rosbags writes them for pkg/msg types)."""
    consts, fields = store.fielddefs[name]
    lines = [f"{typ} {cname}={value}" for cname, typ, value in consts]
    for fname, desc in fields:
        if fname == "structure_needs_at_least_one_member":
            continue
        kind, payload, count = _element(desc)
        if kind == Nodetype.BASE:
            base, limit = payload
            text = f"string<={limit}" if base == "string" and limit else base
        else:
            text = _written_name(payload)
        lines.append(f"{text}{count} {fname}")
    return "\n".join(lines) + "\n"


def _element(desc: Any) -> tuple[Any, Any, str]:
    """A field's element (kind, payload) and its .msg array suffix ("", "[]", "[N]", "[<=N]")."""
    kind, payload = desc
    if kind not in (Nodetype.ARRAY, Nodetype.SEQUENCE):
        return kind, payload, ""
    (element_kind, element), size = payload
    suffix = "[]" if size == 0 else f"[<={size}]" if kind == Nodetype.SEQUENCE else f"[{size}]"
    return element_kind, element, suffix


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
