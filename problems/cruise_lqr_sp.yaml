name: cruise_lqr_sp
description: >
  explorer_sp (screw and four planes, 13.6 kg positively buoyant) cruising straight and level at
  1.5 m/s at 5 m depth. Trim: least shaft power over the screw and the planes. LQR on everything
  but the along-track position; the discrete LQI (0.5 s) integrates the depth and heading errors.
  Recovery from a 0.5 m depth and 10 deg heading offset on the nonlinear model.
vehicle: {name: explorer_sp}
initial:
  position_m: [0.0, 0.0, 5.0]
controls:
  schedule:
    - {t_s: 0.0, screw_rpm: 173.0}
linear:
  condition: cruise
  speed_m_s: 1.5
  design_states: [y_m, depth_m, roll_deg, pitch_deg, heading_deg, u_m_s, v_m_s, w_m_s, p_deg_s, q_deg_s, r_deg_s]
  integral_states: [depth_m, heading_deg]
  sample_time_s: 0.5
  recovery_duration_s: 60.0
