"""What the controller is asked to follow: a hold point or a verified OCP optimum."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..names import NX


@dataclass
class HoldPoint:
    """Hold a position and attitude (SI state vector; velocities zero)."""

    state: np.ndarray

    def states(self, times) -> np.ndarray:
        return np.tile(np.asarray(self.state, float), (len(np.atleast_1d(times)), 1))

    def controls(self, times):
        return None

    def end_time(self) -> float:
        return float("inf")


@dataclass
class TrackSolution:
    """Track a collocation optimum (``solution.json``); held at its final state afterwards."""

    solution: object          # cyclo_ocp.ocp.solution.Solution
    to_cartesian: object      # vehicle channels -> controller controls
    vehicle_nu: int

    def end_time(self) -> float:
        return float(self.solution.tf)

    def states(self, times) -> np.ndarray:
        t = np.clip(np.atleast_1d(np.asarray(times, float)), 0.0, self.end_time())
        X = np.asarray(self.solution.state_at(t), float).reshape(len(t), -1)
        X = X[:, :NX]
        X[np.asarray(times) > self.end_time(), 6:] = 0.0   # at rest after the manoeuvre
        return X

    def controls(self, times):
        t = np.clip(np.atleast_1d(np.asarray(times, float)), 0.0, self.end_time())
        U = np.asarray(self.solution.control_at(t), float).reshape(len(t), -1)[:, :self.vehicle_nu]
        return np.array([self.to_cartesian(u) for u in U])
