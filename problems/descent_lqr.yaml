name: descent_lqr
description: >
  explorer_cp sinking vertically at a steady 0.5 m/s from 5 m depth, screw stopped, attitude
  within 2 deg of level (left free, the least-power descent pitches the nose down to shed the
  hull's broadside drag). Trim: least shaft power, every CP at no less than 60 rpm. The depth
  grows, so it is left out of the regulator (and the descent rate, w, is regulated instead);
  the discrete LQI (0.5 s) integrates the heading error. Recovery from a 0.5 m north and
  10 deg heading offset on the nonlinear model.
vehicle: {name: explorer_cp}
initial:
  position_m: [0.0, 0.0, 5.0]
linear:
  condition: descent
  descent_rate_m_s: 0.5
  fixed_controls: {screw_rpm: 0.0}
  cp_bias_rpm: 60.0
  max_tilt_deg: 2.0
  design_states: [x_m, roll_deg, pitch_deg, heading_deg, u_m_s, v_m_s, w_m_s, p_deg_s, q_deg_s, r_deg_s]
  integral_states: [heading_deg]
  sample_time_s: 0.5
  offset_position_m: [0.5, 0.0, 0.0]
  offset_euler_deg: [0.0, 0.0, 10.0]
  recovery_duration_s: 60.0
