"""Simulation: integrators (CVODES, fixed-step RK4), control schedules, manoeuvre figures."""

from .integrate import Trajectory, simulate, simulate_cvodes, simulate_rk4, state_vector

__all__ = ["Trajectory", "simulate", "simulate_cvodes", "simulate_rk4", "state_vector"]
