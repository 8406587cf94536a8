"""Classic optimal control problems solved with the public ``cyclo_ocp.ocp`` API.

    python examples/classic_ocps.py            # each problem against its exact/published optimum
    python examples/classic_ocps.py --orders   # also the measured convergence orders (slower)

Every function is bound by argument name (``lambda x, u: ...``, ``lambda xf: ...``);
units are those of the published statements (dimensionless unless stated).

* Bryson-Denham (Bryson & Ho, *Applied Optimal Control*, 1975, sec. 3.11): a state
  constraint x <= l; for l <= 1/6 the optimum of 1/2 int u^2 dt is exactly 4 / (9 l).
* Brachistochrone (Johann Bernoulli 1696): minimum time down a frictionless wire; the
  optimum is the cycloid through the end point, tf = phi_f sqrt(R / g), with
  (phi_f - sin phi_f) / (1 - cos phi_f) = x_f / y_f and R = y_f / (1 - cos phi_f).
* Minimum-time double integrator with a speed limit: |u| <= 1, |v| <= v_max, rest to
  rest over d >= v_max^2: accelerate, coast, brake, tf = d / v_max + v_max exactly.
* Goddard rocket (COPS 3.0, Dolan, More & Munson 2004, problem "rocket"): maximise the
  final altitude; published optimum h(tf) = 1.01283 (to the 6 digits printed there).
  A bang-singular-bang thrust: shown with continuous controls that stay within
  0 <= T <= T_max at every time, and the altitude the re-simulated rocket reaches.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.optimize import brentq

from cyclo_ocp.ocp import OCP, Constraint, DirectCollocation, Objective, TrajectoryGuess, simulate_solution


# IPOPT relaxes every bound by bound_relax_factor (default 1e-8, relative): where bounds
# are active the optimum then beats the exact one by ~1e-8. The documented settings turn
# that off so that the bounds hold exactly (docs/ocp_library.md, "tolerances").
EXACT_BOUNDS = {"bound_relax_factor": 0.0}


@dataclass
class Result:
    """One classic problem solved: its optimum and the reference value."""

    name: str
    value: float
    reference: float
    reference_kind: str  # "exact" or "published"
    settings: str
    solution: object
    ocp: object

    @property
    def error(self) -> float:
        return abs(self.value - self.reference)


# --------------------------------------------------------------------------- Bryson-Denham
BRYSON_L = 1.0 / 9.0


def bryson_denham(intervals: int = 9, controls: str = "continuous", tol: float = 1e-10) -> Result:
    """min 1/2 int_0^1 u^2 dt, x' = v, v' = u, x(0) = x(1) = 0, v(0) = -v(1) = 1, x <= l.

    With N a multiple of 3 the junctions of the constrained arc (t = 3 l, 1 - 3 l) fall
    on mesh points and the exact optimum (u linear on the unconstrained arcs, x cubic)
    lies in the discrete space of Radau-3 with continuous controls.
    """
    ocp = OCP(lambda x, u: ca.vertcat(x[1], u[0]), nx=2, nu=1, tf=1.0,
              objective=Objective.min_integral(lambda u: 0.5 * u[0] ** 2),
              x_ub=[BRYSON_L, np.inf], state_names=["x", "v"], control_names=["u"])
    ocp.fix_initial_state([0.0, 1.0]).add_terminal_state([0, 1], [0.0, -1.0])
    method = DirectCollocation(intervals=intervals, scheme="radau", degree=3, controls=controls, tol=tol,
                               ipopt_options=EXACT_BOUNDS)
    sol = method.solve(ocp)
    return Result("Bryson-Denham (l = 1/9)", sol.objective, 4.0 / (9.0 * BRYSON_L), "exact",
                  f"radau 3, N = {intervals}, {controls} controls, tol {tol:g}, exact bounds", sol, ocp)


# --------------------------------------------------------------------------- brachistochrone
BRACH_G, BRACH_XF, BRACH_YF = 9.81, 2.0, 1.0  # m/s^2, m, m (y measured downwards)


def brachistochrone_exact(xf: float = BRACH_XF, yf: float = BRACH_YF, g: float = BRACH_G) -> float:
    """Descent time (s) along the cycloid from (0, 0) at rest to (xf, yf)."""
    phi = brentq(lambda f: (f - np.sin(f)) / (1.0 - np.cos(f)) - xf / yf, 1e-3, 2 * np.pi - 1e-3, xtol=1e-15)
    R = yf / (1.0 - np.cos(phi))
    return float(phi * np.sqrt(R / g))


def brachistochrone(intervals: int = 10, controls: str = "continuous", tol: float = 1e-10) -> Result:
    """min tf, x' = v sin(theta), y' = v cos(theta), v' = g cos(theta), from rest at the origin."""
    g = BRACH_G

    def f(x, u):
        return ca.vertcat(x[2] * ca.sin(u[0]), x[2] * ca.cos(u[0]), g * ca.cos(u[0]))

    ocp = OCP(f, nx=3, nu=1, tf=(0.1, 5.0), objective=Objective.min_time(), u_lb=0.0, u_ub=np.pi,
              state_names=["x", "y", "v"], control_names=["theta"])
    ocp.fix_initial_state([0.0, 0.0, 0.0])
    ocp.add_boundary(Constraint(lambda xf: xf[:2], [BRACH_XF, BRACH_YF], [BRACH_XF, BRACH_YF], "end_point"))
    guess = TrajectoryGuess.linear([0, 0, 0], [BRACH_XF, BRACH_YF, 5.0], 1.0, u=[1.0])
    sol = DirectCollocation(intervals=intervals, scheme="radau", degree=3, controls=controls, tol=tol,
                            ipopt_options=EXACT_BOUNDS).solve(ocp, guess)
    return Result("brachistochrone to (2, 1) m", sol.tf, brachistochrone_exact(), "exact",
                  f"radau 3, N = {intervals}, {controls} controls, tol {tol:g}, exact bounds", sol, ocp)


# --------------------------------------------------------------------------- double integrator
DI_D, DI_VMAX = 1.0, 0.5


def double_integrator_speed_limit(intervals: int = 10, controls: str = "constant", tol: float = 1e-10) -> Result:
    """min tf, x' = v, v' = u, |u| <= 1, |v| <= v_max, rest to rest over d.

    With d = 1, v_max = 0.5: tf = 2.5, switches at t = 0.5 and 2.0, i.e. at 1/5 and 4/5
    of tf: on mesh points when N is a multiple of 5, where piecewise-constant controls
    hold the exact optimum (the state is piecewise quadratic, exact for Radau 3).
    """
    ocp = OCP(lambda x, u: ca.vertcat(x[1], u[0]), nx=2, nu=1, tf=(0.5, 10.0), objective=Objective.min_time(),
              u_lb=-1.0, u_ub=1.0, x_lb=[-np.inf, -DI_VMAX], x_ub=[np.inf, DI_VMAX],
              state_names=["x", "v"], control_names=["a"])
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [DI_D, 0.0])
    sol = DirectCollocation(intervals=intervals, scheme="radau", degree=3, controls=controls, tol=tol,
                            ipopt_options=EXACT_BOUNDS).solve(ocp)
    return Result("min-time double integrator, |v| <= 0.5", sol.tf, DI_D / DI_VMAX + DI_VMAX, "exact",
                  f"radau 3, N = {intervals}, {controls} controls, tol {tol:g}, exact bounds", sol, ocp)


# --------------------------------------------------------------------------- Goddard rocket
GODDARD_PUBLISHED = 1.01283  # COPS 3.0 (Dolan, More & Munson 2004), final altitude


def goddard_ocp() -> OCP:
    """The COPS 3.0 Goddard rocket: states (h, v, m), control T, all scaled by h0, g0, m0."""
    h0, m0, g0 = 1.0, 1.0, 1.0
    hc, vc, mc, Tc = 500.0, 620.0, 0.6, 3.5
    c = 0.5 * np.sqrt(g0 * h0)
    Dc = 0.5 * vc * m0 / g0
    Tmax = Tc * g0 * m0

    def f(x, u):
        h, v, m = x[0], x[1], x[2]
        drag = Dc * v**2 * ca.exp(-hc * (h - h0) / h0)
        return ca.vertcat(v, (u[0] - drag) / m - g0 * (h0 / h) ** 2, -u[0] / c)

    ocp = OCP(f, nx=3, nu=1, tf=(0.05, 1.0), tf_guess=0.2, objective=Objective.maximise(mayer=lambda xf: xf[0]),
              x_lb=[h0, 0.0, mc * m0], x_ub=[np.inf, np.inf, m0], u_lb=0.0, u_ub=Tmax,
              state_names=["h", "v", "m"], control_names=["T"])
    ocp.fix_initial_state([h0, 0.0, m0]).add_terminal_state([2], [mc * m0])
    return ocp


def goddard(intervals: int = 100, controls: str = "continuous", tol: float = 1e-10) -> Result:
    """Maximise h(tf) of the COPS Goddard rocket (free tf, m(tf) = m_c)."""
    ocp = goddard_ocp()
    guess = TrajectoryGuess(np.linspace(0, 0.2, 11), np.column_stack([1 + 0.01 * np.linspace(0, 1, 11),
                                                                      0.1 * np.ones(11),
                                                                      1 - 0.4 * np.linspace(0, 1, 11)]),
                            1.75 * np.ones((11, 1)), 0.2)
    method = DirectCollocation(intervals=intervals, scheme="radau", degree=3, controls=controls, tol=tol,
                               max_iter=1000, ipopt_options=EXACT_BOUNDS)
    sol = method.solve(ocp, guess)
    return Result("Goddard rocket (COPS)", sol.objective, GODDARD_PUBLISHED, "published",
                  f"radau 3, N = {intervals}, {controls} controls, tol {tol:g}, exact bounds", sol, ocp)


# --------------------------------------------------------------------------- convergence orders
def convergence(problem, sizes, **kw) -> list[tuple[int, float, float]]:
    """(N, |error|, observed order vs the previous N) for ``problem(intervals=N, **kw)``."""
    rows, prev = [], None
    for n in sizes:
        r = problem(intervals=n, **kw)
        order = np.log(prev[1] / r.error) / np.log(n / prev[0]) if prev and r.error > 0 else np.nan
        rows.append((n, r.error, order))
        prev = (n, r.error)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--orders", action="store_true", help="also measure convergence orders")
    args = ap.parse_args(argv)
    results = [bryson_denham(), brachistochrone(), double_integrator_speed_limit(), goddard()]
    print(f"{'problem':44s} {'optimum':>16s} {'reference':>16s} {'|difference|':>12s}  settings")
    for r in results:
        print(f"{r.name:44s} {r.value:16.10f} {r.reference:16.10f} {r.error:12.2e}  {r.settings} "
              f"({r.reference_kind}; {r.solution.status})")
    god = results[-1]
    sim = simulate_solution(god.solution, god.ocp, points_per_interval=20)
    print(f"Goddard: thrust within [0, 3.5] at {sim.t.size} re-simulation points: max T = {sim.u.max():.6f}; "
          f"re-simulated h(tf) = {sim.x[-1, 0]:.7f} (collocated {god.value:.7f})")
    if args.orders:
        print("\nconvergence (|error| and observed order against the previous N):")
        cases = [("brachistochrone, constant", brachistochrone, [5, 10, 20, 40], dict(controls="constant")),
                 ("brachistochrone, continuous", brachistochrone, [2, 4, 8], dict(controls="continuous")),
                 ("Bryson-Denham, constant", bryson_denham, [9, 18, 36, 72], dict(controls="constant")),
                 ("Bryson-Denham, continuous", bryson_denham, [3, 6, 9, 18], dict(controls="continuous")),
                 ("speed-limited DI, constant", double_integrator_speed_limit, [6, 12, 24, 48],
                  dict(controls="constant")),
                 ("speed-limited DI, continuous", double_integrator_speed_limit, [6, 12, 24, 48],
                  dict(controls="continuous"))]
        for name, fn, sizes, kw in cases:
            for n, err, order in convergence(fn, sizes, **kw):
                print(f"  {name:30s} N = {n:4d}  |error| = {err:.3e}  order {order:5.2f}")
        print("\nGoddard final altitude (published 1.01283 to 6 digits) by mesh and IPOPT tolerance:")
        for controls in ("constant", "continuous"):
            for tol in (1e-8, 1e-10):
                vals = [goddard(intervals=n, controls=controls, tol=tol) for n in (50, 100, 200)]
                print(f"  {controls:10s} tol {tol:g}: " + ", ".join(
                    f"N = {r.solution.n_intervals}: {r.value:.7f} ({r.solution.status})" for r in vals))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
