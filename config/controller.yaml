# ros__parameters of the controller node.
/**:
  ros__parameters:
    model: full
    model_config: ""           # the controller's own model; it may differ from the plant
    rate: 50.0                 # Hz
    kp: 0.0                    # fraction of the tip error corrected at once
    ki: 2.0                    # 1/s
    transition: 1.5            # s: a new target is approached along the straight line over this time (minimum jerk)
    control_law: integral      # integral | mpc (QP over the coming pressures: valve lag, pressure and slew limits)
    feedback_delay: 0.15       # s: how much later a command shows in the measured tip; the feedback compares with the reference that old
    feedback_filter: 0.1       # s: low-pass on a measured pose, truth or motion capture (the trunk rings at about 3 Hz)
    estimate_filter: 0.0       # s: low-pass on tip_estimate (the estimator filters the pots already)
    max_pressure: 120000.0     # Pa; the gateway's limit (at most 1.5 bar) still applies after this
    nominal_pressure: 30000.0  # Pa; redundant inputs are pulled towards it
    reach_tolerance: 0.001     # m
    feedback_timeout: 0.5      # s
    feedback: estimate         # estimate (tip_estimate) | truth (tip_pose, simulation) | a PoseStamped topic
    policy: ""                 # a policy file (.npz, docs/learning.md) as the control law instead; "" = the tip controller
    pressure_topic: pressure_readback  # with a policy: its observation's pressures (pressure on the CAN backend)
    start_enabled: true
