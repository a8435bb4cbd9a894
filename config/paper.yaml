# The seed paper's planar model of the BHA trunk: Behl, Escande, Pathak, Merzouki, Mishra,
# "Dynamic modelling of multi section bionic manipulator: application to Robotino-XT",
# IMAACA 2012, Table 1. Every physical value: {value, unit, source}; a source starting with
# "assumed:" is not in the paper. See docs/model.md ("The paper model") for the equations.
model: paper

bellows:                       # the same for all six bellows (the paper gives one set)
  youngs_modulus: {value: 155000.0, unit: Pa, source: "Table 1: E of the equivalent pipe (1,55,000 N/m^2)"}
  mean_radius: {value: 0.0341, unit: m, source: "Table 1: mean radius R_M of the equivalent pipe"}
  second_moment_of_area: {value: 8.71989e-08, unit: m^4, source: "assumed: thin-walled tube, I = pi R_M^3 S_P with R_M = 0.0341 m and wall S_P = 0.0007 m (Table 1); the paper gives no I"}
  mass_per_length: {value: 1.643, unit: kg/m, source: "Table 1: mass per unit length M"}
  length: {value: 0.1014, unit: m, source: "Table 1: length L of the equivalent pipe"}
  flow_area: {value: 0.00365308, unit: m^2, source: "assumed: A_f = pi R_M^2, the area the paper's pressure term uses; the paper gives no A_f"}

fluid_density: {value: 1.225, unit: kg/m^3, source: "Table 1: density of fluid (air)"}

# Order s1_b1, s1_b2, s1_b3 (first bending section, at the base), s2_b1, s2_b2, s2_b3.
pressures: {value: [500.0, 600.0, 800.0, 500.0, 700.0, 900.0], unit: Pa,
            source: "Table 1: PA1, PA2, PA3, PB1, PB2, PB3 (two rows are labelled 'third bellow'; read in table order)"}
flow_velocities: {value: [6.0, 6.4, 6.8, 6.0, 7.0, 7.4], unit: m/s,
                  source: "Table 1: V, V2, V3, V4, V5, V6"}
# Transverse (+x) force on section 1's plate and on section 2's plate (the tip).
plate_forces: {value: [4.0, -4.0], unit: N,
               source: "Table 1: F_verti1, F_verti2; read as the total force on each section's end plate, not per bellows"}

mesh:
  elements_per_bellows: 9      # Behl et al. 2012, section 4: nine elements per beam
  mass_matrix: lumped          # lumped: the paper's eq. (8); consistent: Hermite-interpolated

time_integration:
  dt: {value: 0.001, unit: s, source: "assumed: 1 ms fixed step (the paper states no scheme or step)"}
  spectral_radius_infinity: {value: 1.0, unit: "1", source: "assumed: 1 = Newmark average acceleration, no numerical damping; < 1 = HHT-alpha"}
  rayleigh_mass: {value: 0.0, unit: 1/s, source: "assumed: none; the paper neglects damping"}
  rayleigh_stiffness: {value: 0.0, unit: s, source: "assumed: none; the paper neglects damping"}
