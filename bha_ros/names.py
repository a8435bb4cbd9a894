"""Names every layer shares: the valve channels' order and the default ROS namespace.

The bottom of the package: imports nothing of bha_ros, so every module may import it.
"""
from __future__ import annotations

# Full channel order of the six bending bellows: section 1 (base) then section 2.
BELLOWS_NAMES: tuple[str, ...] = ("s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3")

# The two channels after the bellows: the rotation section (two arc tubes, a revolute joint
# about the last plate) and the compliant gripper (the same principle in another plane).
END_EFFECTOR_NAMES: tuple[str, ...] = ("rotation", "gripper")

# All eight channels of the valve terminal in full channel order: the bellows, then the
# rotation section, then the gripper.
CHANNEL_NAMES: tuple[str, ...] = BELLOWS_NAMES + END_EFFECTOR_NAMES

# Every node lives under this namespace unless remapped (`--ros-args -r __ns:=/other`), so
# that two arms can run side by side and `ros2 run bha_ros simulator` matches the docs.
DEFAULT_NAMESPACE = "bha"
