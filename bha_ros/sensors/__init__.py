"""Sensor models of the arm as its hardware reports it (pure code, no rclpy).

`sampling` holds the shared rate/delay machinery, `pressure_readback` the valve terminal's
pressure read-back, `string_pots` the potentiometers' ADC counts and their calibration,
`calibration_file` the YAML file `bha calibrate-pots` writes and the estimator reads.
"""
