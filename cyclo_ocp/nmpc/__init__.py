"""Closed-loop nonlinear MPC (issue 8): controller, estimator, plant, disturbances, loop.

The issue names the package ``mpc/``; it lives here as ``nmpc`` so that it does not clash
with the command module :mod:`cyclo_ocp.mpc` (``python -m cyclo_ocp.mpc``).

* :mod:`.prediction` the controller's model (per-CP Cartesian controls, RK4 step);
* :mod:`.controller` the NMPC (real-time iteration or converged SQP, condensed QP);
* :mod:`.estimator` the EKF on the state augmented with the current (offset-free);
* :mod:`.plant`, :mod:`.reference_map` the plant (reference CP map, perturbed hull);
* :mod:`.waves`, :mod:`.disturbances` linear waves (JONSWAP), current, noise;
* :mod:`.fallback`, :mod:`.loop`, :mod:`.reference` the loop and what it follows;
* :mod:`.scenario` a problem's ``mpc`` section turned into all of the above;
* :mod:`.output` trajectory.csv and plots.
"""
