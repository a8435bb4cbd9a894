# The vendor's (robotino_msgs) pressure command of the Compact BHA, subscribed on
# set_bha_pressures: exactly 8 values, bar, in channel order.
float32[] pressures
