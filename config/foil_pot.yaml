# Foil-pot calibration (the vendor's `foilPot`, docs/hardware.md): gripper opening (m) =
# open_opening * (V - closed_volts) / (open_volts - closed_volts), V = counts * full_scale /
# max_counts. Read by the simulator's foil-pot model (board_sensors.gripper_opening).
#
# ASSUMED, not a calibration of any arm: what the foil pot measures is not documented; the
# suite takes it for a flex sensor along a gripper finger, reading the opening between the
# fingertips. Calibrate yours with two readings: fingers closed, and open at a measured width.
adc:
  full_scale: {value: 5.0, unit: V, source: "hardware description: 10-bit ADC on a 5 V reference"}
  max_counts: 1023
foil_pot:
  closed_volts: {value: 1.2, unit: V, source: "assumed: no public calibration (mid-low of the ADC range)"}
  open_volts: {value: 3.2, unit: V, source: "assumed: no public calibration (2 V span, mid-high of the range)"}
  open_opening: {value: 0.08, unit: m, source: "assumed: the full model's vented gripper, fingertips 8 cm apart (config/arm.yaml)"}
