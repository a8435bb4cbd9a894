"""Festo valve terminal over CAN: pure codec, channel map, python-can transport and client,
and an emulator of the terminal for tests and demos. No rclpy here."""
