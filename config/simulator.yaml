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
