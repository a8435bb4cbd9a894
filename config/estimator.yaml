# ros__parameters of the estimator node (tip pose from the string pots; docs/validation.md).
/**:
  ros__parameters:
    model_config: ""           # full model for the correction; "" = share/bha_ros/config/arm.yaml
    pot_calibration: ""        # "" = share/bha_ros/config/string_pots.yaml (bha calibrate-pots writes one)
    use_raw_counts: false      # true: apply pot_calibration to raw_counts, ignore the driver's lengths
    pressure_topic: pressure   # measured pressures for the correction; "" = constant curvature only
    correction: true
    correction_rate: 50.0      # Hz, largest rate of the correction's static solves (in practice: the pot rate)
    correction_tolerance: 100.0  # Pa
    filter: 0.1                # s, low-pass on the measured lengths without pressures (longer: less noise, more lag)
    residual_filter: 0.5       # s, with pressures: low-pass on measured minus model lengths
    pot_noise: 0.5             # ADC counts, for the covariance
    method_error: 0.0015       # m, covariance floor (measured accuracy of the corrected method)
    method_error_angle: 0.01   # rad
    pressure_timeout: 1.0      # s
    frame_id: bha_base
