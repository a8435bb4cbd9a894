"""The live viewer: the suite's topics served to Foxglove over its WebSocket protocol.

`topics` says which topics and what the Foxglove channel of each carries (pure);
`server` wraps the Foxglove SDK's WebSocket server. The rclpy node is bha_ros/nodes/viewer.py.
"""
