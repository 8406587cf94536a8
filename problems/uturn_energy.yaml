name: uturn_energy
description: >
  Minimum-energy U-turn of explorer_cp at 0.1 m/s on its CPs alone, in a fixed 20.6 s: the time
  the paper's Table 7 settings (10 deg/s case) take in this model (`reproduce` row; the paper's
  own 18 s is out of reach here: the minimum time under the same 165 rpm bound is 19.8 s).
  Turn 180 deg and leave at 0.1 m/s, every CP within 165 rpm, phases free, screw stopped.
  Paper: 1.98 Wh; the same settings replayed here: 2.20 Wh (`reproduce`).
vehicle: {name: explorer_cp}
initial:
  position_m: [0.0, 0.0, 7.0]
  velocity_m_s: [0.1, 0.0, 0.0]
controls:
  schedule:
    - {t_s: 0.0, cp2_rpm: 165, cp4_rpm: 165, cp2_phase_deg: 97, cp4_phase_deg: 97,
       cp1_rpm: 150, cp3_rpm: 150, cp1_phase_deg: 278, cp3_phase_deg: 278}
simulation: {duration_s: 20.6, dt_s: 0.05, integrator: rk4}
manoeuvre: {kind: uturn, heading_change_deg: 180.0}
ocp:
  objective: min_energy
  final_time_s: 20.6
  control_bounds: {cp1_rpm: [0.0, 165.0], cp2_rpm: [0.0, 165.0], cp3_rpm: [0.0, 165.0], cp4_rpm: [0.0, 165.0]}
  fixed_controls: {screw_rpm: 0.0}
  state_bounds: {pitch_deg: [-10.0, 10.0], roll_deg: [-10.0, 10.0]}
  terminal:
    heading_deg: {value: -180.0, tol: 0.0}
    u_m_s: {value: 0.1, tol: 0.01}
    v_m_s: {value: 0.0, tol: 0.01}
    r_deg_s: {value: 0.0, tol: 0.5}
    depth_m: {value: 7.0, tol: 0.2}
  mesh: {scheme: radau, degree: 3, intervals: 30}
  ipopt: {mu_strategy: adaptive}
paper: {source: "Table 7: r = 10 deg/s, 18 s", energy_Wh: 1.98, replay_energy_Wh: 2.09}
