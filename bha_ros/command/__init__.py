"""Pure logic of the pressure_command gateway: set-point validation, slew limiting and the
stale-command watchdog. Time is always passed in (seconds), never read from a clock here,
so the node decides which clock rules (wall or ROS sim time) and tests are exact."""
