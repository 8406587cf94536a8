name: hover_lqr
description: >
  explorer_cp hovering at 5 m depth, screw stopped. Trim: least shaft power with every CP
  spinning at no less than 80 rpm (the bias that keeps the rotors' force, which goes as rpm
  squared, under control). LQR on all twelve states; the discrete LQI (0.5 s, the MPC's sample
  time) integrates the depth and heading errors. Recovery from a 0.5 m depth and 10 deg heading
  offset on the nonlinear model.
vehicle: {name: explorer_cp}
initial:
  position_m: [0.0, 0.0, 5.0]
linear:
  condition: hover
  fixed_controls: {screw_rpm: 0.0}
  cp_bias_rpm: 80.0
  integral_states: [depth_m, heading_deg]
  sample_time_s: 0.5
  offset_position_m: [0.0, 0.0, 0.5]
  offset_euler_deg: [0.0, 0.0, 10.0]
  recovery_duration_s: 60.0
  # the CPs push in the body x-z plane only: at rest sway (v) and the east position (y) are
  # out of their reach (see docs/linear_design.md), so y is left out of the regulator
  design_states: [x_m, depth_m, roll_deg, pitch_deg, heading_deg, u_m_s, v_m_s, w_m_s, p_deg_s, q_deg_s, r_deg_s]
