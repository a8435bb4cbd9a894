"""Metrics and plots of arm responses, from model runs or recorded bags (no ROS imports)."""
