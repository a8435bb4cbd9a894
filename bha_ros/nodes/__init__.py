"""Thin rclpy nodes: they translate topics, services and parameters to the pure packages."""
