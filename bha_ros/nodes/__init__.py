"""Thin rclpy nodes: they translate topics, services and parameters to the pure packages."""

# Every node lives under this namespace unless remapped (`--ros-args -r __ns:=/other`), so
# that two arms can run side by side and `ros2 run bha_ros simulator` matches the docs.
DEFAULT_NAMESPACE = "bha"
