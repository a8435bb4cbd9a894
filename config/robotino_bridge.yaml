# ros__parameters of the robotino_bridge node (the vendor's robotino_msgs interface; docs/ros.md).
# backend and pressure_topic are set by the suite's table (bha bringup --robotino-bridge).
/**:
  ros__parameters:
    readings_topic: /bha_readings              # robotino_msgs/BHAReadings, latched (the vendor's name)
    pressures_topic: /set_bha_pressures        # robotino_msgs/SetBHAPressures, 8 values in bar
    compressor_service: /set_compressor_enabled  # robotino_msgs/SetCompressorsEnabled
    simulator_compressor_service: set_compressors_enabled  # backend sim: the simulator's (std_srvs/SetBool)
    resend_rate: 10.0                          # Hz: the last command again while its publisher is there
    take_over: false                           # true: take the arm from its owner (the controller)
