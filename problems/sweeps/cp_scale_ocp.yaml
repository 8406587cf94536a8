name: cp_scale_ocp
description: >
  How far the OCP headlines move with the CP model's known error: CP force and shaft power
  scaled together by 0.7-1.3 (vehicle.cp_thrust_scale = vehicle.cp_power_scale) on the
  minimum-time U-turn (uturn.yaml) and heave (heave.yaml) and the minimum-energy U-turn in
  20.6 s (uturn_energy.yaml) and heave in 6 s from 0.5 m/s (heave_energy.yaml). The factor
  scales the OCP model, its verification and the reference check alike. The CP model misses
  Benedict's measured hover thrust by -42 / -29 % (docs/propeller_reference.md), so the 1.3
  end is the plausible side (docs/studies.md, "The CP model's error").
base: ../uturn.yaml
command: solve
sets: [ocp.ipopt.max_iter=600]
axes:
  - key: base
    values: [../uturn.yaml, ../heave.yaml, ../uturn_energy.yaml, ../heave_energy.yaml]
  - key: vehicle.cp_thrust_scale
    values: [0.7, 0.85, 1.0, 1.15, 1.3]
    also: [vehicle.cp_power_scale]
plots: [final_time_s, energy_Wh, objective]
