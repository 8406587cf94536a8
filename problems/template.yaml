# An annotated problem file: every section of the schema, with what each key means.
# The full reference (types, defaults, limits) is docs/problem_files.md, generated from
# cyclo_ocp/spec/schema.py by `python -m cyclo_ocp.docs`. Units are in the key names
# (_m, _s, _deg, _rpm, _m_s, _deg_s); everything is SI inside the toolkit.
#
#   python -m cyclo_ocp.simulate problems/template.yaml    # flies `controls` for `simulation`
#   python -m cyclo_ocp.solve problems/template.yaml       # solves `ocp`, verifies by re-simulation
#
# This one: a minimum-energy pure heave of the CP vehicle, 7 -> 10 m in a fixed 8 s.

name: template                      # output goes to runs/<command>/template unless --out DIR
description: Annotated template - minimum-energy heave of explorer_cp in 8 s.

vehicle:
  name: explorer_cp                 # explorer_sp (fins + screw) or explorer_cp (+ four CPs), or a YAML path
  neutral_buoyancy: false           # true sets the displacement to the wet mass (explorer_cp already is)
  overrides: {}                     # vehicle-file values by dotted key, e.g. {hull.crossflow_drag_coefficient: 0.9}
  cp_thrust_scale: 1.0              # factor on every CP force, 0.3-3 (a sensitivity study: docs/studies.md)
  cp_power_scale: 1.0               # factor on every CP shaft power, 0.3-3

environment:
  current_m_s: [0.0, 0.0, 0.0]      # constant current in NED (north, east, down)

initial:
  position_m: [0.0, 0.0, 7.0]       # north, east, depth of the centre of buoyancy
  euler_deg: [0.0, 0.0, 0.0]        # roll, pitch, heading
  velocity_m_s: [0.0, 0.0, 0.0]     # body-frame surge, sway, heave
  rates_deg_s: [0.0, 0.0, 0.0]      # body-frame p, q, r
  # trim: {controls: [screw_rpm, elevator_deg], level: true}   # trim for steady running at the initial surge

controls:                           # the schedule that `simulate` flies and `solve` starts from
  interpolation: constant           # hold each keyframe (constant) or ramp between them (linear)
  schedule:
    - {t_s: 0.0, cp1_rpm: 200, cp2_rpm: 200, cp3_rpm: 160, cp4_rpm: 160,
       cp1_phase_deg: 180, cp2_phase_deg: 180, cp3_phase_deg: 180, cp4_phase_deg: 180}   # 180 deg: force down

simulation:
  duration_s: 8.0
  dt_s: 0.02                        # output step (and the step of rk4)
  integrator: rk4                   # rk4 (fixed step) or cvodes (adaptive, rtol/atol)
  rtol: 1.0e-8
  atol: 1.0e-9

# autopilot: {depth_m: 10.0, channels: [elevator_deg]}   # the depth autopilot (fin-steered replays)

manoeuvre:                          # which figures summary.json reports
  kind: heave                       # none, straight, turning_circle, uturn or heave
  depth_change_m: 3.0

ocp:
  objective: min_energy             # min_time, min_energy or weighted (time_weight, energy_weight_per_Wh)
  final_time_s: 8.0                 # fixed final time; omit it and give final_time_bounds_s for free time
  control_bounds:                   # [lower, upper] in the key's unit, inside the vehicle's limits
    cp1_rpm: [0.0, 243.0]
    cp2_rpm: [0.0, 243.0]
    cp3_rpm: [0.0, 243.0]
    cp4_rpm: [0.0, 243.0]
  fixed_controls: {screw_rpm: 0.0}  # held over the whole manoeuvre
  rate_limits: {}                   # e.g. {elevator_deg: 5.0}: |rate| <= 5 deg/s (an actuator state)
  control_rate_weights: {}          # e.g. {cp1_rpm: 1e-3}: penalise the squared rate
  state_bounds:                     # over the whole manoeuvre
    pitch_deg: [-10.0, 10.0]
    roll_deg: [-10.0, 10.0]
  terminal:                         # final value and half-width of the box (0: equality)
    depth_m: {value: 10.0, tol: 0.0}
    u_m_s: {value: 0.0, tol: 0.01}
    w_m_s: {value: 0.0, tol: 0.01}
    pitch_deg: {value: 0.0, tol: 1.0}
  # corridor: {axis: y_m, center_m: 0.0, half_width_m: 2.0}
  # keep_out: [{center_m: [5.0, 0.0], semi_axes_m: [1.0, 1.0]}]
  guess: simulate                   # first guess: fly `controls` (simulate) or hold the initial state (linear)
  # guess_file: runs/solve/template/solution.json   # warm start from an earlier solve
  mesh:
    scheme: radau                   # radau, legendre or hermite-simpson
    degree: 3
    intervals: 30
    controls: constant              # constant per interval, or continuous (polynomial)
  verification:                     # the optimum is re-simulated with CVODES and must stay within these
    position_tol_m: 0.05
    attitude_tol_deg: 1.0
    max_refinements: 3              # mesh refinements until it does
  ipopt: {mu_strategy: adaptive}    # passed to IPOPT as is
  # solver: ipopt                  # or fatrop (needs mesh.derivatives: casadi; measured slower here, docs/speed.md)

# mpc:                              # read by `python -m cyclo_ocp.mpc` (closed loop; docs/mpc.md)
#   controller: nmpc                # nmpc, or lqr (the `linear` section's LQR with allocation, same loop)
#   mode: rti                       # rti: one Gauss-Newton SQP step per sample; converged: SQP to tolerance
#   max_sqp_iter: 15                # converged mode: iterations per sample at most
#   sqp_tol: 1.0e-4                 # converged mode: control step (of its scale), gap, decrement (of the cost)
#   horizon_intervals: 20
#   sample_time_s: 0.25
#   duration_s: 120.0
#   settling_s: 30.0                # errors are reported from here on
#   seed: 0                         # every random draw (plant, waves, current, noise): bit-for-bit runs
#   hold_position_m: [0.0, 0.0, 10.0]   # default: initial.position_m
#   hold_heading_deg: 0.0
#   heading: hold                   # free: weather-optimal, the bow turned into the estimated mean load
#   # heading_sector_deg: [-60, 60]  # free: allowed headings (NED deg, clockwise min -> max)
#   # track_solution: runs/solve/heave/solution.json   # track a verified optimum instead of holding
#   weights: {position: [20.0, 200.0, 40.0], attitude: [5.0, 5.0, 40.0], velocity: [5, 5, 5, 1, 1, 5],
#             terminal_factor: 5.0, control: 1.0e-3, power: 1.0e-3, rate: 0.5}
#   rate_limits: {cp_rpm_s: 190.0, fin_deg_s: 20.0, screw_rpm_s: 190.0}
#   soft_tilt_deg: 10.0             # soft |roll|, |pitch| limit, slack costed:
#   slack_weight: 1000.0
#   slack_weight_linear: 100.0
#   qp_solver: daqp                 # daqp, qpoases or osqp (condensed QP)
#   preview: false                  # feed the predicted wave kinematics over the horizon
#   preview_error: {delay_s: 0.0, phase_noise_deg: 0.0, amplitude_noise: 0.0, confidence: true}
#                                   # the predictor's errors; confidence: weight the preview by them
#   preview_source: oracle          # oracle (the true sea, with preview_error) or sensor (up-wave wave sensor)
#   wave_sensor: {distance_m: 50.0, noise_m: 0.01, window_s: 60.0, sample_s: 0.25, n_frequencies: 30,
#                 ridge: 0.001, confidence: true}   # sensor: where it is, the fit, the confidence weights
#   estimator: {enabled: true, current_walk_m_s: 0.005, initial_current_sigma_m_s: 0.3}
#   fault: {cp: cp1, time_s: 60.0, told: true}   # cp: null for no fault
#   fault_detection: {enabled: false, threshold: 40.0, drift: 2.0}   # CUSUM per CP; an alarm re-plans
#   plant: {perturbation: 0.10, cp_map: reference}  # hull coefficients x (1 + U(-p, p)); reference CP map
#   current: {sigma_m_s: 0.02, time_constant_s: 60.0}  # Gauss-Markov part on top of environment.current_m_s
#   waves: {kind: jonswap, hs_m: 1.0, tp_s: 8.0, direction_deg: 180.0, gamma: 3.3, components: 64,
#           water_depth_m: null}  # kind: none, regular or jonswap
#   noise: {position_m: 0.01, attitude_deg: 0.1, velocity_m_s: 0.005, rate_deg_s: 0.05}
#   targets: {position_rms_m: 0.10, position_max_m: 0.30, depth_rms_m: 0.05, heading_rms_deg: 2.0}
#   jit: true                       # compile the model Jacobian with gcc (cached)
#   backend: python                 # python, or c: the exported C library (python -m cyclo_ocp.mpc export; rti + daqp)

paper: {source: "Table 8: 1.54 Wh with the paper's hand-picked settings (over 6 s, from 0.5 m/s of heave)"}
