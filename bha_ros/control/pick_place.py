"""A pick-and-place task for the controller (pure): its phases and where the object must lie.

Phases, each a tip target (the last plate's centre, base frame) held for a while, some with
an end-effector goal sent at their start: above the object, open, descend, close (the
object becomes the tip's payload), lift, rotate, carry above the place point, place (descend
and open). The object's start is the gripper's tool centre at the pick point as the
controller will reach it: the controller's own inverse statics, warm-started along the same
sequence of targets (the redundant bellows leave the plate's orientation to the solver, and
the tool centre sits 0.11 m beyond the plate), at the gripper's joint angle 0.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.control.tip_controller import TipController
from bha_ros.errors import BhaError
from bha_ros.model.end_effector import EndEffectorParams
from bha_ros.model.interface import ArmModel


@dataclass(frozen=True)
class Phase:
    """One phase: its name, the tip target held (m), and the end-effector goals sent at its
    start (gripper opening m, rotation angle rad; None: none)."""

    name: str
    tip_m: np.ndarray
    gripper_m: float | None = None
    rotation_rad: float | None = None


@dataclass(frozen=True)
class PickPlacePlan:
    """The phases in order and the object's start (its centre, base frame, m)."""

    phases: tuple[Phase, ...]
    object_m: np.ndarray


def plan_pick_place(law: TipController, model: ArmModel, params: EndEffectorParams, pick_m: np.ndarray,
                    place_m: np.ndarray, lift_m: float, turn_rad: float) -> PickPlacePlan:
    """The task between two tip positions (m): approach and leave `lift_m` above them (base z),
    turn the held object by `turn_rad` after the lift. `law` is the controller's (its model,
    gains); `model` the arm model `law` solves on.

    Raises:
        BhaError: a tip target the controller's model cannot reach, or a turn outside the
            rotation joint's range.
    """
    up = np.array([0.0, 0.0, lift_m])
    params.rotation_pressure_pa(turn_rad)  # in the joint's range, or EndEffectorRangeError (a BhaError)
    closed, opened = params.gripper_limits_m
    phases = (Phase("above", pick_m + up), Phase("open", pick_m + up, gripper_m=opened),
              Phase("descend", pick_m), Phase("close", pick_m, gripper_m=closed), Phase("lift", pick_m + up),
              Phase("rotate", pick_m + up, rotation_rad=turn_rad), Phase("carry", place_m + up),
              Phase("place", place_m), Phase("release", place_m, gripper_m=opened))
    start, solved = None, {}
    for phase in phases:
        ff = law.inverse_statics(phase.tip_m, start)
        if not ff.reachable:
            raise BhaError(f"pick and place: the {phase.name} target {np.round(phase.tip_m, 4).tolist()} m is "
                           f"{ff.distance_m * 1e3:.1f} mm beyond the model's reach")
        start = solved[phase.name] = ff.pressures_pa
    # The tool centre of the statics at the descend pressures (rotation and gripper at 0 Pa).
    tool = model.static(solved["descend"]).gripper_pose
    return PickPlacePlan(phases, tool[:3].copy())
