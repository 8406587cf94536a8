name: rpm_cap
description: >
  The CP rpm cap against the minimum time of the CP U-turn (uturn.yaml: 0.1 m/s in and out,
  180 deg, screw stopped; shipped cap 165 rpm, the paper's Table 7 top setting) and of the
  rest-to-rest CP heave (heave.yaml: 7 m to 10 m; shipped cap 243 rpm, Table 8). The same cap
  bounds all four rotors. The reference surrogate is fitted up to 350 rpm.
base: ../uturn.yaml
command: solve
sets: [ocp.ipopt.max_iter=600]
axes:
  - key: base
    values: [../uturn.yaml, ../heave.yaml]
  - key: ocp.control_bounds.cp1_rpm.1
    values: [120.0, 165.0, 243.0, 320.0]
    also: [ocp.control_bounds.cp2_rpm.1, ocp.control_bounds.cp3_rpm.1, ocp.control_bounds.cp4_rpm.1]
plots: [final_time_s, energy_Wh, figures.area_m2, figures.advance_m, solve_time_s]
