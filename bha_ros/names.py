"""Names every layer shares: the bellows' channel order and the default ROS namespace.

The bottom of the package: imports nothing of bha_ros, so every module may import it.
"""
from __future__ import annotations

# Full channel order of the six bending bellows: section 1 (base) then section 2.
BELLOWS_NAMES: tuple[str, ...] = ("s1_b1", "s1_b2", "s1_b3", "s2_b1", "s2_b2", "s2_b3")

# Every node lives under this namespace unless remapped (`--ros-args -r __ns:=/other`), so
# that two arms can run side by side and `ros2 run bha_ros simulator` matches the docs.
DEFAULT_NAMESPACE = "bha"
