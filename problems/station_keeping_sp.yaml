name: station_keeping_sp
description: >
  The station-keeping scenario for explorer_sp: fins (rudder, elevator, dive planes) and the
  screw only, no CPs. Same point (10 m, heading north), same 0.3 m/s current from ahead,
  same JONSWAP sea (Hs 1 m, Tp 8 s) and noise, same 2 m / 20 deg start. The screw can push
  along the axis only and the planes act only with the 0.3 m/s of water the current brings,
  so it shows plainly what a fin-and-screw vehicle can and cannot hold (docs/mpc.md).
vehicle: {name: explorer_sp}
environment:
  current_m_s: [-0.3, 0.0, 0.0]
initial:
  position_m: [2.0, 0.0, 10.0]
  euler_deg: [0.0, 0.0, 20.0]
mpc:
  controller: nmpc
  horizon_intervals: 20
  sample_time_s: 0.25
  duration_s: 120.0
  settling_s: 30.0
  seed: 1
  preview: true
  hold_position_m: [0.0, 0.0, 10.0]
  hold_heading_deg: 0.0
  current: {sigma_m_s: 0.02, time_constant_s: 60.0}
  waves: {kind: jonswap, hs_m: 1.0, tp_s: 8.0, direction_deg: 180.0}
  noise: {position_m: 0.01, attitude_deg: 0.1, velocity_m_s: 0.005, rate_deg_s: 0.05}
  targets: {position_rms_m: 0.10, position_max_m: 0.30, depth_rms_m: 0.05, heading_rms_deg: 2.0}
