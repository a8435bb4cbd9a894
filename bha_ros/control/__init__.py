"""Pure control laws for the tip (no ROS)."""
