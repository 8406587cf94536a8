"""Extended Kalman filter on the state augmented with the current: offset-free MPC.

z = [x (12); v_c (3)], with the current a random walk (the standard disturbance model of
offset-free MPC: Pannocchia and Rawlings 2003; Maeder, Borrelli, Morari 2009). Process
model: the controller's discrete step with fluid velocity v_c (plus the wave velocity when
the wave field is previewed); measurement: the full state with white noise (an INS/DVL
navigation solution). A constant unmodelled force shows up as a constant apparent current,
which the controller then counters, so a constant current leaves no steady offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..names import NX
from .prediction import PredictionModel


@dataclass(frozen=True)
class EKFSettings:
    """Noise levels of the filter (standard deviations, per sample where noted)."""

    process_position_m: float = 1e-3
    process_attitude_rad: float = 1e-3
    process_velocity_m_s: float = 5e-3
    process_rate_rad_s: float = 2e-3
    current_walk_m_s: float = 5e-3          # per sample
    initial_current_m_s: float = 0.3
    measurement_floor: float = 1e-3          # added to the measurement noise model (never singular)
    enabled: bool = True                     # False: the current estimate stays at its prior (zero)


class AugmentedState:
    """The estimate ``z`` = (the 12 vehicle states, the NED current (m/s)) split into its parts;
    shared by the Python filter and the C library's."""

    @property
    def x(self) -> np.ndarray:
        return self.z[:NX].copy()

    @property
    def current(self) -> np.ndarray:
        return self.z[NX:].copy()


class CurrentEKF(AugmentedState):
    """EKF on [x; current] with the controller's model."""

    def __init__(self, model: PredictionModel, settings: EKFSettings, meas_sigmas: np.ndarray):
        self.m, self.s = model, settings
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", model.nu)
        p = ca.SX.sym("p", model.np_)
        xn = model.step(x, u, p)
        self.jac = ca.Function("ekf_jac", [x, u, p], [xn, ca.jacobian(xn, x), ca.jacobian(xn, p[0:3])])
        q = np.repeat([settings.process_position_m, settings.process_attitude_rad,
                       settings.process_velocity_m_s, settings.process_rate_rad_s], 3)
        self.Q = np.diag(np.concatenate([q**2, np.full(3, settings.current_walk_m_s**2)]))
        self.Q[14, 14] = (0.1 * settings.current_walk_m_s) ** 2    # vertical current: nearly fixed
        r = np.asarray(meas_sigmas, float) + settings.measurement_floor
        self.R = np.diag(r**2)
        self.z = None
        self.P = None

    def reset(self, x0: np.ndarray, current_guess=(0.0, 0.0, 0.0)):
        self.z = np.concatenate([np.asarray(x0, float), np.asarray(current_guess, float)])
        p0 = np.concatenate([np.full(NX, 1e-2), np.full(3, self.s.initial_current_m_s**2)])
        self.P = np.diag(p0)

    def predict(self, u: np.ndarray, v_wave=np.zeros(3), a_wave=np.zeros(3), health=None):
        """Propagate with the applied control over one sample (wave kinematics if previewed)."""
        p = self.m.stage_parameters(self.current + v_wave, a_wave, health)
        xn, A, Bv = self.jac(self.z[:NX], u, p)
        F = np.eye(NX + 3)
        F[:NX, :NX] = np.array(A)
        if self.s.enabled:
            F[:NX, NX:] = np.array(Bv)
        self.z[:NX] = np.array(xn).ravel()
        self.P = F @ self.P @ F.T + self.Q
        if not self.s.enabled:
            self.P[NX:, :] = 0.0
            self.P[:, NX:] = 0.0

    def update(self, y: np.ndarray):
        innov = np.asarray(y, float) - self.z[:NX]
        for j in (3, 5):
            innov[j] = math.remainder(innov[j], 2 * math.pi)
        S = self.P[:NX, :NX] + self.R
        K = np.linalg.solve(S, self.P[:NX, :]).T        # (15, 12)
        self.z = self.z + K @ innov
        I_KH = np.eye(NX + 3)
        I_KH[:, :NX] -= K
        self.P = I_KH @ self.P @ I_KH.T + K @ self.R @ K.T   # Joseph form
        self.P = 0.5 * (self.P + self.P.T)
