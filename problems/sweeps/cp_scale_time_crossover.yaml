name: cp_scale_time_crossover
description: >
  The U-turn time crossover of study (a') (the CP vehicle with its screw is faster than the
  fin-steered one up to 1.53 m/s) with CP force and power scaled together by 0.7, 1.0 and
  1.3: the CP vehicle with its screw (240 rpm) and CPs (165 rpm) at 1.2 and 1.6 m/s, the
  entry speeds that bracket the crossover at factor 1 (a crossover outside them reads
  "> 1.6" or "< 1.2"). The fin-steered side has no CPs, so it does not move with the factor:
  its times are study (a')'s (docs/studies.md). Two starts per point (study (a') took four)
  to keep the run short.
base: ../uturn.yaml
command: solve
starts: 2
sets: [ocp.ipopt.max_iter=800, "ocp.fixed_controls={}", "ocp.control_bounds.screw_rpm=[-240.0, 240.0]",
       ocp.final_time_guess_s=20.0]
axes:
  - key: vehicle.cp_thrust_scale
    values: [0.7, 1.0, 1.3]
    also: [vehicle.cp_power_scale]
  - key: initial.velocity_m_s.0
    values: [1.2, 1.6]
    also: [ocp.terminal.u_m_s.value]
plots: [final_time_s, energy_Wh, figures.area_m2]
