# ros__parameters of the pressure_command node, the only gate to the arm.
/**:
  ros__parameters:
    backend: sim               # sim | can
    max_pressure: 150000.0     # Pa, every channel; can never exceed the hardware's 1.5 bar
    # Lower limits of the end effector's channels, if their hardware range is lower than the
    # bellows' (the smaller of each and max_pressure applies).
    max_pressure_rotation: 150000.0  # Pa
    max_pressure_gripper: 150000.0   # Pa
    slew_rate: 1000000.0       # Pa/s = 0.5 bar per 50 ms
    output_rate: 100.0         # Hz
    keepalive_rate: 2.0        # Hz (sim backend)
    watchdog_timeout: 1.0      # s
    watchdog_action: vent      # vent | hold
    # CAN backend only. Empty / sentinel values take config/can.yaml's.
    can_config: ""
    interface: ""              # socketcan | pcan | virtual
    channel: ""                # can0 | PCAN_USBBUS1 | ...
    bitrate: 0                 # bit/s; 0 = can.yaml (1 Mbit/s)
    request_id: -1             # -1 = can.yaml (0x601)
    reply_id: -2               # -1 = any id, -2 = can.yaml
    poll_rate: 20.0            # Hz; sustains 100
