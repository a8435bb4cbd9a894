"""The arm's configuration at one instant, as every model reports it and every layer reads it
(nodes, bags, CLIs, the controller).

The bottom of the package beside bha_ros.names: imports nothing of bha_ros. SI units, base
frame with z along the undeformed arm; pressures in the order of bha_ros.names.BELLOWS_NAMES
(the end effector's two channels, where a model has them, in a field of their own).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ArmSnapshot:
    """The arm's configuration at one instant (or a static equilibrium).

    Attributes:
        time_s: simulated time, s (0 for a static solution).
        pressures_pa: (6,) gauge pressure of each bellows, Pa.
        node_positions_m: one (n_i, 3) array per bellows, FE node positions from the
            bellows' base to its tip, m, base frame.
        bellows_lengths_m: (6,) arc length of each bellows backbone, m.
        plate_poses: (2, 7) pose of each section's end plate: x, y, z (m), then a unit
            quaternion qx, qy, qz, qw.
        tip_velocity: (6,) linear (m/s) then angular (rad/s) velocity of the tip plate.
        extra: model-specific results, JSON-serialisable (e.g. the `full` model's fitted
            arc parameters per section); the CLI adds them to its JSON output.
        end_effector_state: (4,) the rotation joint's angle (rad) and rate (rad/s), the
            gripper's opening between the fingertips (m) and its rate (m/s); empty for a
            model without end effector (the paper model).
        end_effector_pressures_pa: (2,) the rotation and gripper channels' pressures, Pa
            (order bha_ros.names.END_EFFECTOR_NAMES); empty without end effector.
        gripper_pose: (7,) the gripper frame (tool centre between the fingertips): x, y, z
            (m), then qx, qy, qz, qw, base frame; empty without end effector.
        payload_kg: the mass held at the gripper's centre (0 without end effector).
    """

    time_s: float
    pressures_pa: np.ndarray
    node_positions_m: list[np.ndarray]
    bellows_lengths_m: np.ndarray
    plate_poses: np.ndarray
    tip_velocity: np.ndarray = field(default_factory=lambda: np.zeros(6))
    extra: dict = field(default_factory=dict)
    end_effector_state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    end_effector_pressures_pa: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gripper_pose: np.ndarray = field(default_factory=lambda: np.zeros(0))
    payload_kg: float = 0.0

    @property
    def tip_position_m(self) -> np.ndarray:
        """(3,) position of the tip (centre of the last plate), m."""
        return self.plate_poses[-1, :3]

    @property
    def tip_quaternion(self) -> np.ndarray:
        """(4,) orientation of the tip plate as qx, qy, qz, qw."""
        return self.plate_poses[-1, 3:]
