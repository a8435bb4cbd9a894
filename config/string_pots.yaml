# String-pot calibration: bellows length L = rest_length + (V - rest_volts) * gain, with
# V = counts * full_scale / max_counts. Read by the simulator's pot model and by the
# estimator; `bha calibrate-pots` writes a file like this one for your arm.
#
# DEFAULTS, not a calibration of your arm: rest_volts and gain are one public calibration
# of a Compact BHA quoted in the hardware description (gain 500 mm per 1.52 V); rest_length
# is the model's bellows length (config/arm.yaml), because the simulated pots measure each
# bellows on its own (the published rest lengths of section 2, about 0.19-0.2 m, appear to be
# measured from the base and do not apply per bellows).
adc:
  full_scale: {value: 5.0, unit: V, source: "hardware description: 10-bit ADC on a 5 V reference"}
  max_counts: 1023
pots:
  s1_b1:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.626, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
  s1_b2:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.631, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
  s1_b3:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.538, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
  s2_b1:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.806, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
  s2_b2:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.836, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
  s2_b3:
    rest_length: {value: 0.1014, unit: m, source: "default: the model's bellows length (Behl et al. 2012, Table 1)"}
    rest_volts: {value: 0.885, unit: V, source: "default: public Compact BHA calibration (hardware description)"}
    gain: {value: 0.328947, unit: m/V, source: "default: public Compact BHA calibration, 500 mm / 1.52 V"}
