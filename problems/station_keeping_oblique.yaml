name: station_keeping_oblique
description: >
  explorer_cp holds a point at 20 m depth in a 0.4 m/s current from 30 deg off the bow (from
  030) and a JONSWAP sea (Hs 1.5 m, Tp 9 s) from 020 (travelling to 200 deg); 120 s, errors
  counted after 30 s of settling. Issue 18's failing case: with the heading held at 000 the
  current's side component is out of the CPs' reach at rest (they push in the body x-z plane
  only) and the loop fell into a +-10 deg roll limit cycle. Here `heading: free`: the
  weather-optimal heading (after Fossen and Strand 2001) goes to the heading of least
  estimated holding power along the estimated mean load, starting from 000 (docs/mpc.md). `--set mpc.heading=hold` flies the held case.
vehicle: {name: explorer_cp}
environment:
  current_m_s: [-0.34641016, -0.2, 0.0]   # 0.4 m/s from 030: flowing to 210
initial:
  position_m: [0.0, 0.0, 20.0]
  euler_deg: [0.0, 0.0, 0.0]
mpc:
  controller: nmpc
  horizon_intervals: 20
  sample_time_s: 0.25
  duration_s: 120.0
  settling_s: 30.0
  seed: 1
  preview: true
  hold_position_m: [0.0, 0.0, 20.0]
  hold_heading_deg: 0.0
  heading: free
  current: {sigma_m_s: 0.02, time_constant_s: 60.0}
  waves: {kind: jonswap, hs_m: 1.5, tp_s: 9.0, direction_deg: 200.0}
  noise: {position_m: 0.01, attitude_deg: 0.1, velocity_m_s: 0.005, rate_deg_s: 0.05}
  targets: {position_rms_m: 0.10, position_max_m: 0.30, depth_rms_m: 0.05, heading_rms_deg: 2.0}
linear:
  condition: hover
  fixed_controls: {screw_rpm: 0.0}
  cp_bias_rpm: 80.0
  integral_states: [depth_m, heading_deg]
  sample_time_s: 0.25
  design_states: [x_m, depth_m, roll_deg, pitch_deg, heading_deg, u_m_s, v_m_s, w_m_s, p_deg_s, q_deg_s, r_deg_s]
