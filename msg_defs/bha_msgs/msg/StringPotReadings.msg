# One reading of the string potentiometers on the bellows, as a pot driver publishes it
# (the simulator's pot model publishes the same). Per-pot arrays are in `names` order.

# Stamp: when the ADC was read. frame_id: unused (lengths are along each bellows).
std_msgs/Header header

# Bellows each pot measures, e.g. "s1_b2" (section 1, bellows 2).
string[] names

# Raw ADC counts (10-bit: 0..1023 on the full-scale voltage), uncalibrated.
int32[] raw_counts

# Bellows lengths from the calibration L = L_rest + (V - V0) * gain, m. Empty when the
# driver has no calibration (consumers then apply their own to raw_counts).
float64[] lengths
