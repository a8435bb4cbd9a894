# Pressures of the arm's valve channels, gauge, in pascal (1 bar = 100000 Pa). The channels,
# in full channel order: the six bellows s1_b1 s1_b2 s1_b3 s2_b1 s2_b2 s2_b3 (section 1 at the
# base), then rotation and gripper (the end effector).
#
# As a set-point (pressure_setpoint), one of:
# - `names` lists all six bellows (any order, each once), with rotation and/or gripper or not;
# - `names` lists only rotation and/or gripper;
# - `names` is empty and `pressures` holds 6 values (the bellows, in order) or 8 (full order).
# Channels a set-point does not give keep their current set-point. Naming some but not all
# bellows, an unknown or repeated name, or a count that fits no form is refused.
# Elsewhere (pressure, pressure_readback, sim/pressure_command) `names` lists the channels the
# message carries, in full channel order (empty: all six bellows, or all eight).

std_msgs/Header header

# Channel names, e.g. "s1_b2" (section 1, bellows 2), "rotation", "gripper". Empty: see above.
string[] names

# Gauge pressure of each channel, Pa.
float64[] pressures

# Set-points only (pressure_setpoint; empty/false elsewhere). Who sends it: the gateway forwards
# one source at a time, the arm's owner (docs/safety.md). "controller" is the controller node,
# "bha_send" `bha send` (or its --source); empty = anonymous (one source named "anonymous").
string source

# Take the arm from its current owner with this set-point (the owner's set-points are refused
# from then on). False: refused while another source owns the arm.
bool take_over
