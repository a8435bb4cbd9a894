"""The controller's feedback laws by name (light: the command line's choices import it)."""

# "integral": the Jacobian integral law of bha_ros.control.tip_controller; "mpc": the QP over
# the coming pressures with the valve lag and the limits, bha_ros.control.mpc.
CONTROL_LAWS = ("integral", "mpc")
