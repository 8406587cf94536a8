name: heave_pareto
description: >
  Time against energy for the CP heave under the paper's boundary conditions
  (heave_paper_conditions.yaml: from 0.5 m/s of heave at 7 m to 10 m still descending at
  most 0.6 m/s, level within 5 deg, every CP within 243 rpm, screw stopped): energy
  minimised under a sweep of fixed final times, from just above the minimum time (5.1 s)
  to 11 s. Beside the front: the paper's hand-picked Table 8 settings replayed (time to 3 m
  and the energy until then), the minimum-time optimum, the shipped minimum-energy optimum
  in the paper's 6 s, and the minimum-energy optimum with the time left free (1-30 s).
base: ../heave_paper_conditions.yaml
command: solve
sets: [ocp.objective=min_energy, ocp.ipopt.max_iter=600]
axes:
  - key: ocp.final_time_s
    values: [5.3, 5.8, 6.5, 7.5, 9.0, 11.0]
pareto:
  x: final_time_s
  y: energy_Wh
  references:
    - {label: "paper's Table 8 settings replayed", problem: ../heave_cp_replay.yaml, command: simulate,
       x: figures.time_s, y: figures.energy_Wh}
    - {label: "minimum time (heave_paper_conditions.yaml)", problem: ../heave_paper_conditions.yaml}
    - {label: "minimum energy in 6 s (heave_energy.yaml)", problem: ../heave_energy.yaml}
    - {label: "minimum energy, time free", problem: ../heave_paper_conditions.yaml,
       sets: [ocp.objective=min_energy, ocp.ipopt.max_iter=600]}
plots: [energy_Wh, figures.advance_m, figures.max_abs_pitch_deg, solve_time_s]
