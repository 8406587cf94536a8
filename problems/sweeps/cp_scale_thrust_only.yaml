name: cp_scale_thrust_only
description: >
  As cp_scale_ocp.yaml with only the CP thrust scaled (vehicle.cp_thrust_scale 0.7 and 1.3; the
  CP power as fitted): which of the two factors moves each headline.
base: ../uturn.yaml
command: solve
sets: [ocp.ipopt.max_iter=600]
axes:
  - key: base
    values: [../uturn.yaml, ../heave.yaml, ../uturn_energy.yaml, ../heave_energy.yaml]
  - key: vehicle.cp_thrust_scale
    values: [0.7, 1.3]
plots: [final_time_s, energy_Wh, objective]
