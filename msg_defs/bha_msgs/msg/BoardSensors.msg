# The LPC board's sensors besides the string pots, as the simulator (or a board driver)
# reports them (docs/hardware.md: what is known and what is assumed).

std_msgs/Header header

# The foil potentiometer (the vendor's `foilPot`): raw 10-bit ADC reading, 0..1023.
int32 foil_pot_raw_count

# Its wiper voltage, V (raw * 5 / 1023).
float64 foil_pot_voltage

# The gripper opening between the fingertips from the foil pot's calibration, m (assumed:
# the foil pot is a flex sensor along a finger).
float64 gripper_opening

# The supply-pressure switch (the vendor's `pressureSensor`): true while the supply is low.
bool supply_pressure_low

# Whether the compressors are enabled (the board runs them while enabled and the switch is low).
bool compressors_enabled
