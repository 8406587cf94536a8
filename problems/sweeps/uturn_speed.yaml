name: uturn_speed
description: >
  Fins and screw against CPs on the minimum-time U-turn, entry speed 0.1 to 2.0 m/s: the CP
  vehicle on its CPs alone (uturn.yaml: every CP within 165 rpm, phases free, screw stopped,
  planes free) against the fin-steered vehicle (uturn_sp.yaml: rudder and planes within 30 deg),
  each entering at the speed on the axis and leaving at the same speed. The fin-steered
  vehicle's screw cap is raised from 173 to 240 rpm at every speed, so that it can hold the
  2.0 m/s exit (the trim at 2.0 m/s needs 231 rpm). Its final-time guess is paired with the
  speed (about 25 m of turn over the speed); the CP vehicle keeps its own 20 s guess.
  Time, energy and swept area for both, and the crossover speed of each.
base: ../uturn.yaml
command: solve
starts: 4   # the U-turns are non-convex (free phases): each point is the best verified of 4 starts
sets: [ocp.ipopt.max_iter=600]
axes:
  - key: base
    values:
      - {problem: ../uturn.yaml, sets: [ocp.final_time_guess_s=20.0]}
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
