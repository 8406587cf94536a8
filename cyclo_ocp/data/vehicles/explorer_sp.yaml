# Explorer AUV (International Submarine Engineering), as sea-trialled by MUN in August 2006,
# with its twin-blade screw propeller, two dive planes forward and four stern planes.
# Every number is {value, source}. Sources: "Table N" = the seed paper
# (shared/seed/000_2a4cca345178ccfb.txt); "estimate" = a geometric estimate made here;
# "calibration" = fitted here, naming the published figure it was fitted to.
name: explorer_sp
description: >
  Explorer AUV with screw propeller, two dive planes and an X-tail of four stern planes
  modelled as a cruciform (Issac 2011, as in the seed section 3.2).

fluid:
  density_kg_m3: {value: 1025.0, source: "sea water at 10 C"}
  gravity_m_s2: {value: 9.81, source: "standard gravity"}

mass:
  wet_mass_kg: {value: 1432.7, source: "Table 2, vehicle wet mass (includes free-flooding water, which moves with the hull)"}
  displacement_kg: {value: 1446.3, source: "Table 2, total displacement; the 13.6 kg difference is Table 2's net buoyancy"}
  cg_m: {value: [0.003, 0.0, 0.017], source: "Table 2: CG 0.003 m ahead of and 0.017 m below the CB (body z down)"}
  radius_of_gyration_m: {value: [0.244, 1.31, 1.31], source: "estimate: uniform solid cylinder of Table 2 length and diameter, k_x = r/sqrt(2), k_y = k_z = sqrt(L^2/12 + r^2/4)"}

hull:
  length_m: {value: 4.5, source: "Table 2"}
  diameter_m: {value: 0.69, source: "Table 2"}
  nose_length_m: {value: 0.9, source: "estimate: elliptical nose from the Fig. 10 photograph"}
  tail_length_m: {value: 1.3, source: "estimate: parabolic tail cone from the Fig. 10 photograph"}
  tail_end_diameter_m: {value: 0.12, source: "estimate: propeller hub"}
  drag_coefficient: {value: 0.0143, source: "Table 2 (Issac 2011), average drag coefficient of hull and control planes, on the wetted area"}
  drag_reference_area_m2: {value: 8.5, source: "estimate: wetted area of the profile above (8.56 m^2); the reference README's consistency check gives 8.5 m^2"}
  crossflow_drag_coefficient: {value: 1.0, source: "estimate: circular cylinder in subcritical crossflow, Cd 0.8-1.2 (Hoerner 1965, ch. 3)"}
  lift_coefficient_slope: {value: 1.2, source: "estimate: body lift C_y_beta on D^2 for a slender body of revolution (Hoerner 1965; as used by Prestero 2001)"}
  lift_centre_fraction: {value: 0.24, source: "estimate: hull lift acts 0.24 L aft of the CB (Prestero 2001 places it at -0.65 of the hull length from the nose)"}
  strips: {value: 24, source: "numerical: strips for the crossflow integral"}
  roll_damping_ratio: {value: 0.1, source: "estimate: skin-friction roll damping of a body of revolution, as a damping ratio of the hydrostatic roll mode (Fossen 2021 Sec. 8.4 practice)"}
  pitch_damping_ratio: {value: 0.1, source: "estimate: as for roll, for the low-speed hydrostatic pitch mode"}

fin_defaults:
  span_m: {value: 0.36, source: "Table 2, control plane span"}
  chord_m: {value: 0.36, source: "Table 2, control plane chord"}
  effective_aspect_ratio: {value: 2.0, source: "seed section 3.2: geometric AR 1, the hull root acts as a wall"}
  stall_angle_deg: {value: 25.0, source: "estimate: NACA 0025 at AR 2 and Re ~ 5e5 (Whicker & Fehlner 1958 low-AR data)"}
  cd0: {value: 0.012, source: "estimate: NACA 0025 profile drag at Re ~ 5e5 (Abbott & von Doenhoff 1959)"}
  oswald: {value: 0.9, source: "estimate: span efficiency of a low-AR fin"}
  cd90: {value: 1.2, source: "estimate: flat plate normal to the flow (Hoerner 1965)"}
  deflection_effectiveness: {value: 0.785, source: "calibration: effective per commanded deflection of the cruciform planes (Issac 2011 X-tail model), fitted to Table 6: 5.9 deg rudder gives 22 m at 1.5 m/s (cyclo_ocp.validation.calibration.fit_deflection_effectiveness); Table 6 7.5 deg / 17 m is the unfitted check"}

fins:
  - {name: upper_rudder,   channel: rudder,     position_m: [-1.91, 0.0, -0.375], normal: [0.0, -1.0, 0.0]}
  - {name: lower_rudder,   channel: rudder,     position_m: [-1.91, 0.0,  0.375], normal: [0.0, -1.0, 0.0]}
  - {name: port_elevator,  channel: elevator,   position_m: [-1.91, -0.375, 0.0], normal: [0.0, 0.0, 1.0]}
  - {name: stbd_elevator,  channel: elevator,   position_m: [-1.91,  0.375, 0.0], normal: [0.0, 0.0, 1.0]}
  - {name: port_dive_plane, channel: dive_plane, position_m: [1.14, -0.495, 0.0], normal: [0.0, 0.0, -1.0]}
  - {name: stbd_dive_plane, channel: dive_plane, position_m: [1.14,  0.495, 0.0], normal: [0.0, 0.0, -1.0]}
fin_positions_source: >
  estimate: stern-plane hydrodynamic centres (quarter chord, 42 % of span from the root) 1.91 m aft of
  the CB on the tapered tail (local hull radius 0.22 m); dive planes 1.14 m ahead of the CB at the full
  hull radius. The normal is the direction of the lift of a positive deflection, chosen so that
  positive rudder turns to starboard (r > 0) and positive elevator or dive plane pitches the nose up.

screw:
  diameter_m: {value: 0.65, source: "Table 2"}
  position_m: {value: [-2.41, 0.0, 0.0], source: "estimate: behind the tail cone"}
  wake_fraction: {value: 0.2, source: "Table 2 (Burcher & Rydill 1994)"}
  thrust_deduction: {value: 0.1, source: "Table 2"}
  kt0: {value: 0.3325, source: "calibration: K_T(J) = kt0 (1 - J/j_t0) with K_T(0.65) = 0.105, which makes the thrust at J = 0.65 (Table 2) balance the Cd = 0.0143 drag at 1.5 m/s"}
  j_t0: {value: 0.95, source: "estimate: zero-thrust advance coefficient of a two-blade propeller, pitch ratio ~ 1"}
  kq0: {value: 0.03123, source: "calibration: K_Q(0.65) = 0.01358 gives open-water efficiency 0.80 at J = 0.65 (Table 2)"}
  j_q0: {value: 1.15, source: "calibration: places the efficiency peak at J = 0.67, inside Table 2's J 0.6-0.7"}
  torque_factor: {value: 1.0, source: "1: the shaft reaction torque acts on the hull"}

cps: []

controls:
  rudder_limit_deg: {value: 30.0, source: "seed section 4.4 (30 deg rudder)"}
  elevator_limit_deg: {value: 30.0, source: "estimate, as the rudder"}
  dive_plane_limit_deg: {value: 30.0, source: "estimate, as the rudder"}
  screw_limit_rpm: {value: 600.0, source: "estimate: Explorer reaches 2.5 m/s (seed section 3.2) at about 300 rpm in this model"}
  cp_limit_rpm: {value: 350.0, source: "envelope of the CP force map (Table 6 tops at 310 rpm)"}
