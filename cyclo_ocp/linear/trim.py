"""Trim as a small NLP: the least shaft power among the settings that hold a steady condition.

Unknowns z = [free controls; phi, theta; nu (6)]; position and heading are given. The
equations are those of a steady flight (Fossen 2021, Sec. 8.1 and 12.1):

    nu_dot = f_nu(x, u) = 0                         (six dynamics equations)
    [phi_dot, theta_dot, psi_dot] = [0, 0, U / R]   (constant attitude; a turn of radius R)
    z_dot = w_descent                               (steady depth rate)
    x_dot^2 + y_dot^2 = U^2  (U > 0)  or  x_dot = y_dot = 0  (U = 0)

    min_z  sum of shaft powers   s.t. the equations above, channel limits,
                                       |CP speed| >= bias (the rotors keep authority)

solved with IPOPT. When IPOPT finds no feasible point, the least-squares residual of the
equations is minimised instead (always feasible) and reported, so that a condition no
setting can hold is returned with its residual rather than as an error.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from ..names import NX
from ..vehicle.model import VehicleModel


@dataclass(frozen=True)
class TrimCondition:
    """A steady condition (SI).

    Attributes
    ----------
    speed : horizontal speed over the water (m/s)
    descent_rate : steady z_dot, positive down (m/s)
    turn_radius : radius of a steady turn (m), positive to starboard; None for straight
    position : NED position of the CB (m)
    heading : psi (rad)
    fixed : {channel index: SI value} held at the trim
    cp_bias : least rotor speed of every CP (rad/s)
    max_tilt : bound on |roll| and |pitch| at the trim (rad)
    """

    speed: float = 0.0
    descent_rate: float = 0.0
    turn_radius: float | None = None
    position: tuple = (0.0, 0.0, 5.0)
    heading: float = 0.0
    fixed: dict = field(default_factory=dict)
    cp_bias: float = 0.0
    max_tilt: float = 0.5

    @property
    def yaw_rate(self) -> float:
        """psi_dot of the condition (rad/s)."""
        return 0.0 if not self.turn_radius else self.speed / self.turn_radius


@dataclass
class TrimPoint:
    """A solved (or best-effort) trim.

    Attributes
    ----------
    x, u : state (12) and controls (all channels), SI
    residual : infinity norm of the steady-flight equations at (x, u) (SI: m/s^2, rad/s^2, m/s)
    xdot : the full state derivative at (x, u)
    power_w : shaft power per propulsor (W)
    success : residual <= the tolerance asked for
    message : the solver's status
    """

    x: np.ndarray
    u: np.ndarray
    residual: float
    xdot: np.ndarray
    power_w: np.ndarray
    success: bool
    message: str

    @property
    def total_power_w(self) -> float:
        return float(np.sum(self.power_w))


def _steady_equations(model: VehicleModel, x, u, cond: TrimCondition, current):
    """The residual vector of a steady flight (zero at a trim)."""
    xdot = model.f(x, u, current)
    eqs = [xdot[6:12], xdot[3] - 0.0, xdot[4] - 0.0, xdot[5] - cond.yaw_rate, xdot[2] - cond.descent_rate]
    if cond.speed > 0:
        eqs.append((xdot[0] ** 2 + xdot[1] ** 2 - cond.speed ** 2) / max(cond.speed, 1e-3))
    else:
        eqs += [xdot[0], xdot[1]]
    return ca.vertcat(*eqs), xdot


def _free_channels(model: VehicleModel, cond: TrimCondition) -> list[int]:
    return [j for j in range(model.nu) if j not in cond.fixed]


def _is_cp_speed(model: VehicleModel, j: int) -> bool:
    return model.channels[j].name.startswith("cp") and model.channels[j].name.endswith("_speed")


def _bounds(model: VehicleModel, cond: TrimCondition, free: list[int]):
    lb, ub = [], []
    for j in free:
        c = model.channels[j]
        lo, hi = c.lower, c.upper
        if _is_cp_speed(model, j) and cond.cp_bias > 0:
            lo = max(lo, cond.cp_bias)
        if c.name.endswith("_phase"):
            lo, hi = -4 * np.pi, 4 * np.pi  # a phase is periodic; a box keeps IPOPT from wandering
        lb.append(lo)
        ub.append(hi)
    # |phi|, |theta| within max_tilt; body speeds within 5 m/s; rates within 1 rad/s
    lb += [-cond.max_tilt] * 2 + [-5.0] * 3 + [-1.0] * 3
    ub += [cond.max_tilt] * 2 + [5.0] * 3 + [1.0] * 3
    return np.array(lb), np.array(ub)


def _initial_guess(model: VehicleModel, cond: TrimCondition, free: list[int], u_guess: np.ndarray) -> np.ndarray:
    z_u = []
    k_cp = 0
    for j in free:
        c = model.channels[j]
        val = float(u_guess[j])
        if _is_cp_speed(model, j) or c.name == "screw":
            val = max(val, cond.cp_bias, 10.0)  # spun up: a stopped rotor has a degenerate Jacobian
        if c.name.endswith("_phase") and u_guess[j] == 0.0:
            # diagonal pattern: CP1/CP4 push one way, CP2/CP3 the other; forces and moments cancel
            val = 0.0 if k_cp in (0, 3) else np.pi
            k_cp += 1
        z_u.append(val)
    nu0 = [cond.speed, 0.0, cond.descent_rate, 0.0, 0.0, cond.yaw_rate]
    return np.array(z_u + [0.0, 0.0] + nu0)


def _assemble(model: VehicleModel, cond: TrimCondition, free: list[int], z):
    u = ca.SX.zeros(model.nu)
    for j, v in cond.fixed.items():
        u[j] = v
    for k, j in enumerate(free):
        u[j] = z[k]
    n = len(free)
    x = ca.vertcat(cond.position[0], cond.position[1], cond.position[2], z[n], z[n + 1], cond.heading,
                   z[n + 2:n + 8])
    return x, u


@lru_cache(maxsize=32)
def _solvers(model: VehicleModel, structure: TrimCondition, free: tuple, current: tuple):
    """IPOPT solvers of the minimum-power and least-squares problems of one structure.

    The CP bias and the tilt bound enter only through the variable bounds, so conditions
    that differ in them share the solvers (``structure`` has them zeroed).
    """
    z = ca.SX.sym("z", len(free) + 8)
    x, u = _assemble(model, structure, list(free), z)
    g, _ = _steady_equations(model, x, u, structure, ca.DM(current))
    _, power = model.loads(x, u, ca.DM(current))
    objective = ca.sum1(power) if power.numel() else ca.SX(0)
    opts = {"print_time": False, "ipopt": {"print_level": 0, "tol": 1e-12, "constr_viol_tol": 1e-12,
                                           "max_iter": 500, "sb": "yes"}}
    # scale the power: the equations are O(1) SI, the power O(100 W)
    nlp = ca.nlpsol("trim", "ipopt", {"x": z, "f": objective / 100.0, "g": g}, opts)
    ls = ca.nlpsol("trim_ls", "ipopt", {"x": z, "f": ca.sumsqr(g)}, opts)
    return nlp, ls


def solve_trim(model: VehicleModel, cond: TrimCondition, u_guess: np.ndarray | None = None,
               current=(0.0, 0.0, 0.0), tol: float = 1e-8) -> TrimPoint:
    """The minimum-shaft-power trim of ``cond``, or the least-residual point if none exists.

    Parameters
    ----------
    model : the vehicle
    cond : the steady condition (SI)
    u_guess : SI controls to start from (all channels); fixed channels come from ``cond``
    current : NED ocean current (m/s)
    tol : residual (infinity norm, SI) below which the point counts as a trim
    """
    free = _free_channels(model, cond)
    structure = TrimCondition(cond.speed, cond.descent_rate, cond.turn_radius, tuple(cond.position),
                              cond.heading, _FrozenDict(cond.fixed))
    nlp, ls = _solvers(model, structure, tuple(free), tuple(float(c) for c in current))
    lb, ub = _bounds(model, cond, free)
    z0 = np.clip(_initial_guess(model, cond, free, np.zeros(model.nu) if u_guess is None else u_guess), lb, ub)
    sol = nlp(x0=z0, lbx=lb, ubx=ub, lbg=0, ubg=0)
    status = nlp.stats()["return_status"]
    zs = np.array(sol["x"]).ravel()
    if not nlp.stats()["success"]:
        # the least-squares residual of the equations (always feasible) ...
        zs = np.array(ls(x0=z0, lbx=lb, ubx=ub)["x"]).ravel()
        status = f"{status}; least squares: {ls.stats()['return_status']}"
        # ... and, from that point, the minimum-power problem once more
        sol = nlp(x0=zs, lbx=lb, ubx=ub, lbg=0, ubg=0)
        if nlp.stats()["success"]:
            zs, status = np.array(sol["x"]).ravel(), f"{status}; restarted: {nlp.stats()['return_status']}"
    return evaluate_trim(model, cond, free, zs, current, tol, status)


class _FrozenDict(dict):
    """A hashable dict (the fixed controls as part of a cache key)."""

    def __hash__(self):
        return hash(tuple(sorted(self.items())))


def evaluate_trim(model: VehicleModel, cond: TrimCondition, free: list[int], zs: np.ndarray, current,
                  tol: float, message: str) -> TrimPoint:
    """Numeric trim point from the NLP's solution vector."""
    zs = np.array(zs, dtype=float)
    for k, j in enumerate(free):
        if model.channels[j].name.endswith("_phase"):
            zs[k] = float(np.mod(zs[k] + np.pi, 2 * np.pi) - np.pi)  # phases reported in [-pi, pi)
    z = ca.SX.sym("z", len(zs))
    x, u = _assemble(model, cond, free, z)
    g, xdot = _steady_equations(model, x, u, cond, ca.DM(current))
    _, power = model.loads(x, u, ca.DM(current))
    F = ca.Function("trim_eval", [z], [x, u, g, xdot, power])
    xv, uv, gv, xdv, pv = (np.array(a).ravel() for a in F(zs))
    res = float(np.max(np.abs(gv)))
    return TrimPoint(xv.reshape(NX), uv, res, xdv, pv, res <= tol, message)
