name: heave_energy
description: >
  Minimum-energy heave of explorer_cp from 7 m to 10 m in the paper's 6 s (Table 8), with the
  paper's boundary conditions: starting at 0.5 m/s of heave and arriving at 10 m still
  descending (at most 0.6 m/s), level within 5 deg, on the four CPs alone (rpm <= 243, phases
  free, screw stopped). Paper: 1.54 Wh; its settings replayed here reach 10 m in 5.5 s
  (1.51 Wh, `reproduce`).
vehicle: {name: explorer_cp}
initial:
  position_m: [0.0, 0.0, 7.0]
  velocity_m_s: [0.0, 0.0, 0.5]
controls:
  schedule:
    - {t_s: 0.0, cp1_rpm: 200, cp2_rpm: 200, cp3_rpm: 200, cp4_rpm: 200,
       cp1_phase_deg: 180, cp2_phase_deg: 180, cp3_phase_deg: 180, cp4_phase_deg: 180}
simulation: {duration_s: 6.0, dt_s: 0.02, integrator: rk4}
manoeuvre: {kind: heave, depth_change_m: 3.0}
ocp:
  objective: min_energy
  final_time_s: 6.0
  control_bounds: {cp1_rpm: [0.0, 243.0], cp2_rpm: [0.0, 243.0], cp3_rpm: [0.0, 243.0], cp4_rpm: [0.0, 243.0]}
  fixed_controls: {screw_rpm: 0.0}
  state_bounds: {pitch_deg: [-10.0, 10.0], roll_deg: [-10.0, 10.0]}
  terminal:
    depth_m: {value: 10.0, tol: 0.0}
    w_m_s: {value: 0.3, tol: 0.3}
    u_m_s: {value: 0.0, tol: 0.05}
    v_m_s: {value: 0.0, tol: 0.05}
    pitch_deg: {value: 0.0, tol: 5.0}
    roll_deg: {value: 0.0, tol: 5.0}
  mesh: {scheme: radau, degree: 3, intervals: 30}
  ipopt: {mu_strategy: adaptive}
paper: {source: "Table 8: 6 s, CP1/2 243 rpm, CP3/4 183 rpm", energy_Wh: 1.54}
