# The pressure_command gateway's verdict on set-points (topic setpoint_status). Per source: at
# once when the verdict (accepted, reason, owner) changes, else at most every 0.25 s for the
# newest set-point. The verdict of a set-point stamped t is that of the first status of its
# source stamped t or later.

# stamp: the judged set-point's stamp (ROS time; 0 if it was not stamped).
std_msgs/Header header

# The set-point's source ("anonymous" for an empty source).
string source

# True: forwarded (the source owns the arm). False: refused, the last valid command stays.
bool accepted

# Empty when accepted, else why: not_owner, disabled, inactive, stale, from_future, count,
# unknown_name, duplicate_name, missing_name, not_finite, negative, above_max.
string reason

# One line for the sender, e.g. "arm owned by controller (...): send with take_over ...".
string message

# The source that owns the arm after this verdict; empty: nobody.
string owner
