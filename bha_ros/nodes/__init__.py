"""Thin rclpy nodes: they translate topics, services and parameters to the pure packages."""

from bha_ros.names import DEFAULT_NAMESPACE

__all__ = ["DEFAULT_NAMESPACE"]
