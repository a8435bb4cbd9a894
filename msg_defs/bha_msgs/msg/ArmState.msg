# State of the arm: pressures, bellows shape, plates and tip. SI units, base frame
# (z along the undeformed arm, the seed paper's plane of motion is x-z).

std_msgs/Header header

# Bellows names in the order of every per-bellows array below (s1_b1 ... s2_b3).
string[] bellows_names

# Measured gauge pressure of each bellows, Pa.
float64[] pressures

# Backbone arc length of each bellows, m.
float64[] bellows_lengths

# Number of FE nodes of each bellows; node_positions holds them bellows after bellows,
# from the bellows' base to its tip.
uint32[] node_counts

# Position of every FE node, m.
geometry_msgs/Point[] node_positions

# Pose of each section's end plate (section 1 first), m and unit quaternion.
geometry_msgs/Pose[] plate_poses

# Pose of the tip (centre of the last plate), m and unit quaternion.
geometry_msgs/Pose tip_pose

# Velocity of the tip: linear m/s, angular rad/s.
geometry_msgs/Twist tip_velocity

# The end effector's joints (empty for a model without one, e.g. paper), in the order of
# the arrays below: ["rotation", "gripper"] (bha_ros.names.END_EFFECTOR_NAMES).
string[] joint_names

# Gauge pressure of each joint's channel, Pa.
float64[] joint_pressures

# Position of each joint: rotation angle about the tip's z, rad; gripper opening between the
# fingertips, m.
float64[] joint_positions

# Velocity of each joint: rad/s, m/s.
float64[] joint_velocities
