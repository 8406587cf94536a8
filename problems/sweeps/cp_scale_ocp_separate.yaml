name: cp_scale_ocp_separate
description: >
  As cp_scale_ocp.yaml, with CP force and CP shaft power scaled one at a time (0.7 and 1.3
  each, the other at 1): which of the two moves each headline.
base: ../uturn.yaml
command: solve
sets: [ocp.ipopt.max_iter=600]
axes:
  - key: base
    values: [../uturn.yaml, ../heave.yaml, ../uturn_energy.yaml, ../heave_energy.yaml]
  - key: vehicle.cp_thrust_scale
    values: [0.7, 1.3, 1.0, 1.0]
    paired: {vehicle.cp_power_scale: [1.0, 1.0, 0.7, 1.3]}
plots: [final_time_s, energy_Wh, objective]
