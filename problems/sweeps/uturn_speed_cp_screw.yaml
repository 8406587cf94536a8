name: uturn_speed_cp_screw
description: >
  As uturn_speed, with the CP vehicle allowed its screw too (the same 240 rpm cap as the
  fin-steered vehicle, besides its four CPs within 165 rpm and its planes): the fair
  comparison above 1.2 m/s, where four CPs at 165 rpm cannot hold the exit speed on their
  own. Above 1.5 m/s of hub inflow the CP surrogate extrapolates; the table's
  surrogate_envelope_exceeded column says which points did.
base: ../uturn.yaml
command: solve
starts: 4   # the U-turns are non-convex (free phases): each point is the best verified of 4 starts
sets: [ocp.ipopt.max_iter=800]
axes:
  - key: base
    values:
      - {problem: ../uturn.yaml, sets: ["ocp.fixed_controls={}", "ocp.control_bounds.screw_rpm=[-240.0, 240.0]",
                                        ocp.final_time_guess_s=20.0]}
      - {problem: ../uturn_sp.yaml, sets: ["ocp.control_bounds.screw_rpm=[-240.0, 240.0]"]}
  - key: initial.velocity_m_s.0
    values: [0.1, 0.4, 0.8, 1.2, 1.6, 2.0]
    also: [ocp.terminal.u_m_s.value]
    paired: {ocp.final_time_guess_s: [200.0, 62.0, 31.0, 21.0, 16.0, 13.0]}
compare:
  axis: initial.velocity_m_s.0
  by: base
  figures: [final_time_s, energy_Wh, figures.area_m2]
plots: [final_time_s, energy_Wh, figures.area_m2, figures.advance_m, figures.transfer_m, solve_time_s]
