"""Which topics of a recorded bag are the bha topics: found by message type and last name
segment, under any namespace (or the one asked for)."""
from __future__ import annotations

from dataclasses import dataclass

from bha_ros.bag.errors import BagError
from bha_ros.bag.reader import BagReader

ARM_STATE = "bha_msgs/msg/ArmState"
TIP_POSE = "geometry_msgs/msg/PoseStamped"
PRESSURES = "bha_msgs/msg/BellowsPressures"
TIP_TARGET = "geometry_msgs/msg/PointStamped"
TIP_WRENCH = "geometry_msgs/msg/WrenchStamped"
# The controller's move_tip server publishes its goals on .../move_tip/_action/send_goal/_service_event.
MOVE_TIP_GOAL = "bha_msgs/action/MoveTip_SendGoal_Event"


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
