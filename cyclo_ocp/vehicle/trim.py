"""Steady straight-line trim: the controls and attitude that make nu_dot = 0.

Unknowns: the chosen control channels and [v, w, phi, theta]; the surge speed u is
given and p = q = r = 0. Equations: nu_dot = 0 (six) and, when ``level``, zero depth
rate. Solved in least squares (scipy, exact CasADi Jacobian); the residual is returned
so a caller can tell an exact trim from the best compromise.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .model import VehicleModel


@dataclass
class Trim:
    x: np.ndarray
    u: np.ndarray
    residual: float
    success: bool


def solve_trim(model: VehicleModel, speed: float, controls: list[str], u_base: np.ndarray,
               position=(0.0, 0.0, 0.0), heading: float = 0.0, level: bool = True) -> Trim:
    """Trim for a straight run at surge speed ``speed`` (m/s).

    Parameters
    ----------
    controls : channel names or problem keys to solve for; the others stay at ``u_base``
    u_base : SI controls for the channels not trimmed
    """
    from scipy.optimize import least_squares  # slow to import; only trims need it
    idx = [model.channel_index(c) for c in controls]
    z = ca.SX.sym("z", len(idx) + 4)
    u = ca.SX(ca.DM(np.asarray(u_base, float)))
    for k, j in enumerate(idx):
        u[j] = z[k]
    n = len(idx)
    v, w, phi, theta = z[n], z[n + 1], z[n + 2], z[n + 3]
    x = ca.vertcat(position[0], position[1], position[2], phi, theta, heading, speed, v, w, 0, 0, 0)
    xdot = model.f(x, u, ca.DM.zeros(3))
    res = ca.vertcat(xdot[6:12] * ca.DM([1, 1, 1, 10, 10, 10]), xdot[2] if level else ca.SX(0, 1))
    F = ca.Function("trim_res", [z], [res, ca.jacobian(res, z)])
    lb = np.concatenate([[model.channels[j].lower for j in idx], [-5, -5, -1.2, -1.2]])
    ub = np.concatenate([[model.channels[j].upper for j in idx], [5, 5, 1.2, 1.2]])
    z0 = np.clip(np.concatenate([[0.0] * len(idx), [0, 0, 0, 0]]), lb, ub)
    for j_k, j in enumerate(idx):
        if model.channels[j].unit == "rad_s":
            z0[j_k] = min(ub[j_k], 20.0)  # spin up propulsors so the Jacobian is not degenerate
    sol = least_squares(lambda zz: np.array(F(zz)[0]).ravel(), z0,
                        jac=lambda zz: np.array(F(zz)[1]), bounds=(lb, ub), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    zs = sol.x
    u_out = np.asarray(u_base, float).copy()
    for k, j in enumerate(idx):
        u_out[j] = zs[k]
    x_out = np.array([position[0], position[1], position[2], zs[-2], zs[-1], heading, speed,
                      zs[-4], zs[-3], 0, 0, 0], dtype=float)
    r = float(np.linalg.norm(sol.fun))
    return Trim(x_out, u_out, r, r < 1e-6)
