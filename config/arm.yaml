# The `full` model of the Robotino XT's compact Bionic Handling Assistant (two bending
# sections of three bellows each). Every value carries its unit and source; values marked
# "estimate" are not published anywhere we could find: docs/model.md ("The full model",
# "Parameters") gives the reasoning, and they are the first candidates for identification
# from recorded hardware data. Pressures are gauge, Pa; bellows order s1_b1..s2_b3, bellows 1
# of each section on the base frame's +x axis, then 120 deg steps around z.
model: full

bellows:
  length: {value: [0.1014, 0.1014], unit: m, source: "Behl et al. 2012, Table 1 (bellows length; both sections)"}
  offset: {value: [0.040, 0.040], unit: m, source: "estimate: three bellows of mean radius 0.0341 m touching at 120 deg need r >= 2R/sqrt(3) = 0.039 m"}
  # true: the three bellows of a section are joined along their length (one-piece segment), so
  # a rigid ring ties them at every FE node level; false: they meet only at the plates and bow.
  tied_by_rings: true
  youngs_modulus: {value: 155000.0, unit: Pa, source: "Behl et al. 2012, Table 1 (equivalent pipe)"}
  mean_radius: {value: 0.0341, unit: m, source: "Behl et al. 2012, Table 1"}
  wall_thickness: {value: 0.0007, unit: m, source: "Behl et al. 2012, Table 1"}
  poisson_ratio: {value: 0.4, unit: "1", source: "estimate: polyamide; only sets the torsional stiffness GJ = E I / (1 + nu)"}
  mass_per_length: {value: 1.643, unit: kg/m, source: "Behl et al. 2012, Table 1"}
  axial_stiffness: {value: 5500.0, unit: N/m, source: "estimate: bellows roughly double their length at 1.5 bar, so k = 1.5e5 Pa * A_eff / L"}
  effective_area: {value: 0.003653, unit: m^2, source: "estimate: pi R^2 with the mean radius (bellows effective area on the mean diameter)"}
  stiffening_area: {value: 0.0, unit: m^2, source: "estimate: 0, see docs/model.md (the paper's term uses pi R^2; at 0-1.5 bar it would add 0-550 N of tension per bellows)"}
  flow_area: {value: 0.003653, unit: m^2, source: "estimate: pi R^2, as the paper's pressure term (the paper gives no flow area)"}
  air_density: {value: 1.225, unit: kg/m^3, source: "Behl et al. 2012, Table 1"}
  flow_velocity: {value: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0], unit: m/s, source: "estimate: closed bellows, no through-flow at rest"}

plates:
  mass: {value: [0.06, 0.06], unit: kg, source: "estimate: printed polyamide ring about 0.15 m across"}
  radius: {value: 0.075, unit: m, source: "estimate: must carry bellows of radius 0.034 m at offset 0.04 m"}

# The rotation section and the gripper on the last plate (bha_ros/model/end_effector.py,
# docs/model.md "The end effector"): channel 7 (`rotation`) turns a revolute joint about the
# last plate's normal through its centre; channel 8 (`gripper`) opens and closes the fingers.
# Offsets are in the joint frame (the plate frame turned by the joint angle about its z axis).
# No value here is published: every one is an estimate, to be identified on the hardware.
end_effector:
  rotation:
    angle_at_zero_pressure: {value: 0.0, unit: rad, source: "estimate: the arc tubes' rest shape is the joint's zero"}
    angle_at_max_pressure: {value: 1.5708, unit: rad, source: "estimate: a quarter turn at 1.5 bar; linear in pressure as the bellows' elongation law"}
    time_constant: {value: 0.5, unit: s, source: "estimate: first-order lag of the arc tubes behind their pressure (no published figure)"}
    mass: {value: 0.15, unit: kg, source: "estimate: the rotating part of the rotation section (the old lumped end body 0.25 kg minus the gripper)"}
    com: {value: [0.01, 0.0, 0.03], unit: m, source: "estimate: 3 cm beyond the plate and 1 cm off the joint axis (the arc tubes sit on one side), so turning moves it"}
    gyration_radius: {value: 0.03, unit: m, source: "estimate: a body about 0.1 m across"}
  gripper:
    # pressure closes: open when vented, fingertips touching at 1.5 bar
    opening_at_zero_pressure: {value: 0.08, unit: m, source: "estimate: fingertips 8 cm apart when vented"}
    opening_at_max_pressure: {value: 0.0, unit: m, source: "estimate: fingertips touching at 1.5 bar; linear in pressure"}
    close_time_constant: {value: 1.33, unit: s, source: "estimate: a public driver says about 4 s to close, taken as 3 time constants (95 %)"}
    open_time_constant: {value: 0.67, unit: s, source: "estimate: the same driver says about 2 s to release, 3 time constants"}
    centre: {value: [0.0, 0.0, 0.11], unit: m, source: "estimate: the tool centre between the fingertips, on the joint axis; a payload's centre of mass sits there"}
    mass: {value: 0.10, unit: kg, source: "estimate: fingers and their actuator (the old lumped end body 0.25 kg minus the rotation section)"}
    com: {value: [0.0, 0.0, 0.07], unit: m, source: "estimate: between the rotation section and the fingertips, on the joint axis (the gripper turns about its own axis)"}
    gyration_radius: {value: 0.025, unit: m, source: "estimate"}

base:
  rotation_vector: {value: [0.0, 0.0, 0.0], unit: rad, source: "choice: base frame equal to the world frame, arm pointing up (gravity along -z of the base)"}
gravity: {value: 9.81, unit: m/s^2, source: "standard gravity"}

damping:
  mass_coefficient: {value: 1.1, unit: 1/s, source: "estimate: Rayleigh damping of 5 % at 2 Hz and 15 Hz (the arm's first two mode families), see docs/model.md"}
  stiffness_coefficient: {value: 0.00094, unit: s, source: "estimate: as mass_coefficient"}

numerics:
  elements_per_bellows: 6
  mass_matrix: consistent     # consistent: frequencies converge as h^4; lumped: the seed's
  time_step: {value: 0.01, unit: s, source: "choice: 100 Hz simulator; see docs/performance.md"}
  hht_alpha: {value: -0.3, unit: "1", source: "choice: numerical damping of the highest modes (spectral radius 0.54 at infinity); keeps violent transients (instant 1.5 bar steps) stable"}
  # hht: one HHT-alpha step per time_step (substeps only where Newton fails); adaptive: HHT-alpha
  # substeps within each time_step, their lengths chosen by a local error estimate
  # (docs/validation.md, "Error-controlled time stepping"); the simulator publishes on its period either way
  integrator: hht
  error_tolerance: {value: 0.001, unit: m, source: "choice: adaptive's local error per substep; on the instant 1.5 bar command about 12 times more accurate than the hht step at 10 ms, see docs/validation.md"}

pressure_max: {value: 150000.0, unit: Pa, source: "vendor software's max_pressure, 1.5 bar gauge"}
