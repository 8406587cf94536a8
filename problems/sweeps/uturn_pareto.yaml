name: uturn_pareto
description: >
  Time against energy for the CP U-turn (uturn.yaml: 0.1 m/s in and out, 180 deg, every CP
  within 165 rpm, screw stopped): energy minimised under a sweep of fixed final times, from
  just above the minimum time (19.9 s) to 45 s. Beside the front: the paper's hand-picked
  Table 7 settings (r = 10 deg/s) replayed (time to 180 deg and the energy until then), the
  minimum-time optimum, the shipped minimum-energy optimum in 20.6 s, and the minimum-energy
  optimum with the time left free (within the file's 2-120 s bounds).
base: ../uturn.yaml
command: solve
sets: [ocp.objective=min_energy, ocp.ipopt.max_iter=600]
axes:
  - key: ocp.final_time_s
    values: [20.6, 23.0, 26.0, 30.0, 36.0, 45.0]
pareto:
  x: final_time_s
  y: energy_Wh
  references:
    - {label: "paper's Table 7 settings replayed", problem: ../uturn_cp_10.yaml, command: simulate,
       x: figures.time_s, y: figures.energy_Wh}
    - {label: "minimum time (uturn.yaml)", problem: ../uturn.yaml}
    - {label: "minimum energy in 20.6 s (uturn_energy.yaml)", problem: ../uturn_energy.yaml}
    - {label: "minimum energy, time free", problem: ../uturn.yaml,
       sets: [ocp.objective=min_energy, ocp.ipopt.max_iter=600]}
plots: [energy_Wh, figures.area_m2, solve_time_s]
