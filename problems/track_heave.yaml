name: track_heave
description: >
  explorer_cp tracks the verified minimum-time heave (7 -> 10 m, 7.9 s) of problems/heave.yaml, read from its solution.json, in the
  station-keeping disturbances (0.3 m/s current from the north, JONSWAP Hs 1 m Tp 8 s, noise,
  a plant with the reference CP map and 10 % perturbed hull), then holds its final point.
  The optimum must exist first:
    python -m cyclo_ocp.solve problems/heave.yaml --out runs/solve/heave
  Errors are the distance to the optimum's state at the same time, over the whole run.
vehicle: {name: explorer_cp}
environment:
  current_m_s: [-0.3, 0.0, 0.0]
initial:
  position_m: [0.0, 0.0, 7.0]
mpc:
  controller: nmpc
  horizon_intervals: 20
  sample_time_s: 0.25
  duration_s: 30.0
  settling_s: 0.0
  seed: 1
  preview: true
  track_solution: runs/solve/heave/solution.json
  current: {sigma_m_s: 0.02, time_constant_s: 60.0}
  waves: {kind: jonswap, hs_m: 1.0, tp_s: 8.0, direction_deg: 180.0}
  noise: {position_m: 0.01, attitude_deg: 0.1, velocity_m_s: 0.005, rate_deg_s: 0.05}
