# Pressures of the arm's bellows channels, gauge, in pascal (1 bar = 100000 Pa).
#
# Either `names` lists the channel of each value (any order; the pressure_command gateway
# takes a set-point only with all six channels, each once), or `names` is empty and
# `pressures` holds every channel in the arm's full channel order:
# s1_b1 s1_b2 s1_b3 s2_b1 s2_b2 s2_b3 (section 1 at the base).

std_msgs/Header header

# Channel names, e.g. "s1_b2" (section 1, bellows 2). Empty: full channel order.
string[] names

# Gauge pressure of each channel, Pa.
float64[] pressures
