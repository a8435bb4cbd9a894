# ros__parameters of the simulator node (ros2 run bha_ros simulator --ros-args --params-file ...).
# Every parameter is described, with its range, by `ros2 param describe /bha/simulator <name>`.
/**:
  ros__parameters:
    model: full                # full (3-D, pressure-driven) | paper (the seed's planar model)
    model_config: ""           # "" = share/bha_ros/config/arm.yaml (full) or paper.yaml (paper)
    dt: 0.0                    # s; 0 = the model config's step
    real_time_factor: 1.0      # 0 = as fast as possible
    publish_rate: 100.0        # Hz of simulated time
    markers_rate: 20.0         # Hz; 0 = no markers
    publish_clock: false
    publish_on_command: false
    valve_time_constant: 0.05  # s, estimate: the terminal's closed pressure loop
    valve_rate_limit: 1.5e6    # Pa/s, estimate
    frame_prefix: bha_         # frames bha_base, bha_section1_plate, bha_section2_plate, bha_tip
    mount_frame: world         # parent of bha_base on /tf_static
    mount_xyz: [0.0, 0.0, 0.0] # m
    mount_rpy: [0.0, 0.0, 0.0] # rad
    start_paused: false
    compressors_enabled: true  # at start; service set_compressors_enabled switches them
    # One object the gripper can pick up (full model only; none by default): caught when the
    # gripper closes with its tool centre within capture_distance of the object's centre.
    object:
      enabled: false
      position: [0.0, 0.0, 0.3]  # m, in bha_base, at start
      mass: 0.1                # kg, the payload while held
      width: 0.03              # m across the fingers: the gripper stalls there
      capture_distance: 0.01   # m
    # The arm's own sensors as the hardware reports them (ground truth stays on arm_state,
    # tip_pose and pressure). Defaults marked "hardware" come from the hardware description
    # (docs/hardware.md, "Sensors"); the others are estimates.
    sensors:
      seed: 0
      pressure:                # -> pressure_readback (BellowsPressures, Pa in whole mbar)
        enabled: true
        rate: 20.0             # Hz, hardware: the vendor daemon polls every 50 ms
        resolution: 1.0        # mbar, hardware: integer mbar on the wire
        noise: 2.0             # mbar standard deviation, estimate
        delay: 0.02            # s, estimate
      pots:                    # -> string_pots (StringPotReadings: raw counts + lengths)
        enabled: true
        rate: 20.0             # Hz, hardware: the LPC board streams its status every 50 ms
        noise: 0.5             # ADC counts standard deviation, estimate
        delay: 0.0             # s, estimate
        saturate: true         # clip at the 10-bit ADC's ends, 0 and 1023 counts
        calibration: ""        # "" = share/bha_ros/config/string_pots.yaml
      board:                   # -> board_sensors (BoardSensors: foil pot, supply switch), at pots.rate
        enabled: true
        foil_pot_noise: 0.5    # ADC counts standard deviation, estimate
        foil_pot_calibration: ""  # "" = share/bha_ros/config/foil_pot.yaml (assumed calibration)
    # Virtual arm: be the valve terminal on this CAN bus (interface:channel) instead of taking
    # sim/pressure_command; `bha bringup --backend can --virtual-arm` sets it.
    can_terminal: ""
    can_config: ""             # "" = share/bha_ros/config/can.yaml (ids, channel map)
