name: cp_scale_area_crossover
description: >
  The U-turn swept-area crossover of study (a) (on its CPs alone, screw stopped, the CP
  vehicle sweeps less area than the fin-steered one up to 1.18 m/s) with CP force and power
  scaled together by 0.7, 1.0 and 1.3, at the entry speeds that bracket it. The fin-steered
  side has no CPs: its areas are study (a)'s (docs/studies.md). Two starts per point (study
  (a) took four) to keep the run short.
base: ../uturn.yaml
command: solve
starts: 2
sets: [ocp.ipopt.max_iter=600, ocp.final_time_guess_s=20.0]
axes:
  - key: vehicle.cp_thrust_scale
    values: [0.7, 1.0, 1.3]
    also: [vehicle.cp_power_scale]
  - key: initial.velocity_m_s.0
    values: [0.8, 1.2]
    also: [ocp.terminal.u_m_s.value]
plots: [final_time_s, energy_Wh, figures.area_m2]
