"""Tests of the generic direct-collocation layer (cyclo_ocp.ocp) on problems with known answers."""

from __future__ import annotations

import json

import casadi as ca
import numpy as np
import pytest

from ad_check import assert_derivatives_match_ad, rich_problem
from cyclo_ocp.ocp import (OCP, DirectCollocation, Objective, Scaling, Solution, TrajectoryGuess,
                           corridor_constraint, ellipse_keep_out, make_scheme, with_actuator_states)
from cyclo_ocp.ocp.collocation import legendre_gauss_points, legendre_gauss_radau_points
from cyclo_ocp.ocp.refine import defect_errors, refine_mesh, resimulation_errors, solve_with_refinement

SCHEMES = ["radau", "legendre", "hermite-simpson"]


# --------------------------------------------------------------------------- problems
def double_integrator() -> ca.Function:
    """x = [position (m), velocity (m/s)], u = acceleration (m/s^2)."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    return ca.Function("f", [x, u], [ca.vertcat(x[1], u)])


def min_time_problem(d: float = 1.0, **kw) -> OCP:
    """Rest-to-rest over distance d with |u| <= 1: bang-bang, tf = 2 sqrt(d)."""
    ocp = OCP(double_integrator(), 2, 1, objective=Objective.min_time(), u_lb=-1.0, u_ub=1.0,
              tf=(0.1, 50.0), **kw)
    return ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [d, 0.0])


def min_energy_problem() -> OCP:
    """Rest-to-rest over 1 m in 1 s minimising int u^2: u = 6 - 12 t, x = 3t^2 - 2t^3, J = 12."""
    ocp = OCP(double_integrator(), 2, 1, objective=Objective.min_integral(lambda x, u: u**2), tf=1.0)
    return ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])


def harmonic_oscillator_problem(tf: float) -> OCP:
    """xdot = [x1, -x0] with no controls (a pure simulation through the collocation equations)."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 0)
    ocp = OCP(ca.Function("f", [x, u], [ca.vertcat(x[1], -x[0])]), 2, 0, tf=tf)
    return ocp.fix_initial_state([1.0, 0.0])


def discrete_min_energy(n: int) -> float:
    """Exact optimum of the min-energy problem over piecewise-constant u on n equal intervals.

    With exact integration the terminal conditions are linear in u (A u = b) and the cost
    is h |u|^2, so J* = b^T (A A^T / h)^-1 b (closed form 12 n^2 / (n^2 - 1)).
    """
    h = 1.0 / n
    tk = np.arange(n) * h
    A = np.vstack([np.full(n, h), h * (1.0 - tk - h / 2)])
    b = np.array([0.0, 1.0])
    return float(b @ np.linalg.solve(A @ A.T / h, b))


# --------------------------------------------------------------------------- collocation data
@pytest.mark.parametrize("name", ["radau", "legendre"])
@pytest.mark.parametrize("degree", [2, 3, 4])
def test_collocation_matrices_match_casadi(name, degree):
    sch = make_scheme(name, degree)
    tau_ref = np.array(ca.collocation_points(degree, name))
    C, D, B = (np.array(m) for m in ca.collocation_coeff(list(tau_ref)))
    assert np.allclose(sch.tau, tau_ref, atol=1e-13)
    assert np.allclose(sch.A, C, atol=1e-11)
    assert np.allclose(sch.end, D.ravel(), atol=1e-12)
    assert np.allclose(sch.quad[1:], B.ravel(), atol=1e-12)
    assert abs(sch.quad.sum() - 1.0) < 1e-14


def test_points_and_hermite_simpson_weights():
    assert legendre_gauss_radau_points(3)[-1] == 1.0
    assert np.allclose(legendre_gauss_points(2), 0.5 + np.array([-1, 1]) / (2 * np.sqrt(3)))
    hs = make_scheme("hermite-simpson")
    assert np.allclose(hs.quad, [1 / 6, 2 / 3, 1 / 6]) and hs.order_mesh == 4
    with pytest.raises(ValueError):
        make_scheme("hermite-simpson", 5)


# --------------------------------------------------------------------------- min time
@pytest.mark.parametrize("scheme", SCHEMES)
def test_min_time_double_integrator(scheme):
    # N even: the bang-bang switch at tf/2 falls on a mesh point and piecewise-constant
    # controls integrate exactly, so the discrete optimum equals the analytic one.
    sol = DirectCollocation(intervals=20, scheme=scheme, tol=1e-10).solve(min_time_problem(1.0))
    assert sol.success and sol.status == "Solve_Succeeded"
    assert abs(sol.tf - 2.0) < 2e-8
    assert abs(sol.objective - sol.tf) < 1e-12
    assert np.allclose(sol.u[:10, 0], 1.0, atol=1e-5) and np.allclose(sol.u[10:, 0], -1.0, atol=1e-5)
    assert np.allclose(sol.x_mesh[-1], [1.0, 0.0], atol=1e-9)
    assert sol.scheme == make_scheme(scheme).name and sol.n_intervals == 20


# --------------------------------------------------------------------------- min energy
@pytest.mark.parametrize("scheme", SCHEMES)
def test_min_energy_continuous_controls_exact(scheme):
    # Continuous controls represent u = 6 - 12 t exactly and every scheme integrates the
    # cubic state exactly, so the analytic solution is the discrete one.
    sol = DirectCollocation(intervals=8, scheme=scheme, controls="continuous").solve(min_energy_problem())
    assert sol.success
    assert abs(sol.objective - 12.0) < 1e-8
    t = np.linspace(0.0, 1.0, 23)
    assert np.allclose(sol.state_at(t), np.column_stack([3 * t**2 - 2 * t**3, 6 * t - 6 * t**2]), atol=1e-9)
    assert np.allclose(sol.state_derivative_at(t)[:, 1], 6 - 12 * t, atol=1e-8)
    assert np.allclose(sol.control_at(t)[:, 0], 6 - 12 * t, atol=1e-8)


@pytest.mark.parametrize("scheme", SCHEMES)
def test_min_energy_piecewise_constant_matches_discrete_optimum(scheme):
    n = 10
    sol = DirectCollocation(intervals=n, scheme=scheme).solve(min_energy_problem())
    assert sol.success
    assert abs(sol.objective - discrete_min_energy(n)) < 1e-8
    assert abs(discrete_min_energy(n) - 12 * n**2 / (n**2 - 1)) < 1e-10
    # the piecewise-constant optimum is the analytic one up to O(h^2)
    t = np.linspace(0, 1, 11)
    assert np.max(np.abs(sol.state_at(t)[:, 0] - (3 * t**2 - 2 * t**3))) < 2.0 / n**2


# --------------------------------------------------------------------------- order of accuracy
@pytest.mark.parametrize("scheme,degree,order", [
    ("radau", 2, 3), ("radau", 3, 5), ("legendre", 2, 4), ("legendre", 3, 6), ("hermite-simpson", 3, 4),
])
def test_order_of_accuracy_harmonic_oscillator(scheme, degree, order):
    tf = 2 * np.pi
    exact = np.array([np.cos(tf), -np.sin(tf)])
    err_end, err_mid = [], []
    for n in (8, 16, 32):
        sol = DirectCollocation(intervals=n, scheme=scheme, degree=degree, tol=1e-14).solve(
            harmonic_oscillator_problem(tf))
        assert sol.success
        err_end.append(np.max(np.abs(sol.x_mesh[-1] - exact)))
        tm = 0.5 * (sol.t_mesh[1:] + sol.t_mesh[:-1])
        err_mid.append(np.max(np.abs(sol.state_at(tm) - np.column_stack([np.cos(tm), -np.sin(tm)]))))
    observed = np.log2(err_end[-2] / err_end[-1])
    assert observed > order - 0.2, f"observed order {observed:.2f} < theory {order}"
    if scheme == "hermite-simpson":  # states between mesh points: at least third order
        assert np.log2(err_mid[-2] / err_mid[-1]) > 3 - 0.2


# --------------------------------------------------------------------------- failure reporting
def test_infeasible_problem_reports_ipopt_status():
    # |u| <= 1 for 1 s reaches at most 0.5 m; asking for 10 m is infeasible.
    ocp = OCP(double_integrator(), 2, 1, objective=Objective.min_time(), u_lb=-1, u_ub=1, tf=1.0)
    ocp.fix_initial_state([0, 0]).add_terminal_state([0], [10.0])
    sol = DirectCollocation(intervals=10).solve(ocp)
    assert not sol.success
    assert sol.status == "Infeasible_Problem_Detected"


# --------------------------------------------------------------------------- warm start
def test_warm_start_from_solution_and_json(tmp_path):
    ocp = min_time_problem(1.0)
    nlp = DirectCollocation(intervals=20, scheme="radau").transcribe(ocp)
    cold = nlp.solve()
    assert cold.iterations > 8
    path = tmp_path / "solution.json"
    cold.save(path)
    loaded = Solution.load(path)
    t = np.linspace(0, cold.tf, 17)
    assert np.array_equal(loaded.state_at(t), cold.state_at(t))
    warm = nlp.solve(loaded)  # identical NLP: primal-dual warm start
    assert warm.success and warm.iterations <= 3
    assert abs(warm.tf - cold.tf) < 1e-8
    # onto a finer mesh of another scheme: primal warm start through the polynomials
    from_json = Solution.from_dict(json.loads(path.read_text()))
    finer = DirectCollocation(intervals=40, scheme="legendre").solve(ocp, from_json)
    assert finer.success and abs(finer.tf - 2.0) < 1e-5


def test_guess_from_samples_and_progress_callback():
    log = []
    ocp = min_time_problem(4.0)
    ts = np.linspace(0.0, 5.0, 51)  # crude forward-simulation-like samples
    guess = TrajectoryGuess(ts, np.column_stack([4.0 * ts / 5.0, np.full_like(ts, 0.8)]), np.zeros((51, 1)))
    sol = DirectCollocation(intervals=20, progress=lambda it, J, viol: log.append((it, J, viol))).solve(ocp, guess)
    assert sol.success and abs(sol.tf - 4.0) < 1e-5
    assert len(log) == sol.iterations + 1 and log[-1][2] < 1e-7
    assert sol.function_time <= sol.solve_time


# --------------------------------------------------------------------------- actuator rate limit
def test_control_rate_limit_transform():
    base = min_time_problem(1.0)
    rate = 2.0
    ocp = with_actuator_states(base, [0], -rate, rate)
    assert (ocp.nx, ocp.nu) == (3, 1) and ocp.x_ub[2] == 1.0 and ocp.u_ub[0] == rate
    sol = DirectCollocation(intervals=40).solve(ocp)
    assert sol.success
    # free initial actuator position: u = +1, a linear ramp to -1 in 2/rate s, then -1;
    # tf = 2a + 1 with a^2 + a - 5/6 = 0, i.e. tf = sqrt(13/3) = 2.0817 s.
    assert sol.tf > 2.0 + 0.05
    assert abs(sol.tf - np.sqrt(13 / 3)) < 3e-3
    act = ocp.actuators
    u_pos = act.original_control(sol.x, np.zeros((len(sol.t), 1)))[:, 0]
    assert np.all(np.abs(u_pos) <= 1 + 1e-6)
    slopes = np.diff(sol.x_mesh[:, 2]) / sol.h
    assert np.max(np.abs(slopes)) <= rate + 1e-6
    assert np.max(np.abs(act.rates(sol.u))) <= rate + 1e-6


# --------------------------------------------------------------------------- scaling
def test_scaling_does_not_change_optimum():
    d = 100.0  # tf = 20 s, speeds up to 10 m/s
    tfs = []
    for scaling in (Scaling(), Scaling(x=[1, 1], u=1, t=1, objective=1),
                    Scaling(x=[1e3, 1e-2], u=10, t=100, objective=1e3)):
        sol = DirectCollocation(intervals=20, tol=1e-10).solve(min_time_problem(d, scaling=scaling))
        assert sol.success
        tfs.append(sol.tf)
    assert np.ptp(tfs) / 20.0 < 1e-6 and abs(tfs[0] - 20.0) < 1e-6


def test_automatic_scaling_from_bounds():
    ocp = OCP(double_integrator(), 2, 1, x_lb=[-500, -np.inf], x_ub=[200, np.inf], u_lb=-3, u_ub=2,
              tf=(1.0, 80.0), x0_lb=[0, 4], x0_ub=[0, 4])
    sc = ocp.resolved_scaling()
    assert np.allclose(sc.x, [500, 4]) and np.allclose(sc.u, [3]) and sc.t == 80.0


# --------------------------------------------------------------------------- path constraints
def test_keep_out_and_corridor_path_constraints():
    x, u = ca.SX.sym("x", 4), ca.SX.sym("u", 2)
    f = ca.Function("f", [x, u], [ca.vertcat(x[2], x[3], u[0], u[1])])  # planar point mass
    ocp = OCP(f, 4, 2, objective=Objective.min_time(), u_lb=-1, u_ub=1, tf=(0.5, 20.0))
    ocp.fix_initial_state([0, 0, 0, 0]).add_terminal_state([0, 1, 2, 3], [4, 0, 0, 0])
    ocp.add_path(ellipse_keep_out(4, 2, 0, 1, center=(2.0, 0.0), semi_axes=(0.8, 0.5)))
    ocp.add_path(corridor_constraint(4, 2, index=1, half_width=0.6))
    s = np.linspace(0, 1, 11)
    guess = TrajectoryGuess(5 * s, np.column_stack([4 * s, 0.55 * np.sin(np.pi * s), 0 * s, 0 * s]), tf=5.0)
    sol = DirectCollocation(intervals=30).solve(ocp, guess)
    assert sol.success
    ex = ((sol.x[:, 0] - 2.0) / 0.8) ** 2 + (sol.x[:, 1] / 0.5) ** 2
    assert ex.min() >= 1 - 1e-7 and np.max(np.abs(sol.x[:, 1])) <= 0.6 + 1e-7
    assert sol.tf > 2 * np.sqrt(4.0)  # the detour costs time


# --------------------------------------------------------------------------- refinement
def test_refine_mesh_bisect_double_and_cap():
    mesh = np.full(4, 0.25)
    err = np.array([1e-3, 1e-9, 5e-3, 1e-9])
    assert np.allclose(refine_mesh(mesh, err, 1e-6), [0.125, 0.125, 0.25, 0.125, 0.125, 0.25])
    assert np.allclose(refine_mesh(mesh, err, 1e-6, strategy="double"), np.full(8, 0.125))
    capped = refine_mesh(mesh, err, 1e-6, max_intervals=5)  # only the worst interval splits
    assert np.allclose(capped, [0.25, 0.25, 0.125, 0.125, 0.25])
    assert np.array_equal(refine_mesh(mesh, err * 0, 1e-6), mesh)


def test_error_estimates_and_refinement_loop():
    sol = DirectCollocation(intervals=10, scheme="hermite-simpson").solve(min_energy_problem())
    assert resimulation_errors(sol, min_energy_problem()).max() < 1e-8  # exact for pwc controls
    assert defect_errors(sol, min_energy_problem()).max() < 1e-10
    # nonlinear pendulum swing-up with bounded torque: refinement drives the error down
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], -ca.sin(x[0]) + u)])
    ocp = OCP(f, 2, 1, objective=Objective.min_integral(lambda x, u: u**2), u_lb=-0.6, u_ub=0.6, tf=12.0)
    ocp.fix_initial_state([0, 0]).add_terminal_state([0, 1], [np.pi, 0])
    res = solve_with_refinement(ocp, DirectCollocation(intervals=10), TrajectoryGuess.linear([0, 0], [np.pi, 0], 12.0),
                                tol=1e-6, max_intervals=200)
    errors = [h["max_error"] for h in res.history]
    assert res.converged and res.solution.success
    assert errors[-1] <= 1e-6 < errors[0]
    assert res.solution.n_intervals > 10


# --------------------------------------------------------------------------- construction speed
def test_build_twelve_state_model():
    """The NLP layout of a 12-state model (build speed is a benchmark, not a test)."""
    nx, nu = 12, 8
    x, u, p = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", 2)
    phi, th, psi = x[3], x[4], x[5]
    v = x[6:]
    R = ca.vertcat(
        ca.horzcat(ca.cos(psi) * ca.cos(th), -ca.sin(psi) * ca.cos(phi) + ca.cos(psi) * ca.sin(th) * ca.sin(phi), 0),
        ca.horzcat(ca.sin(psi) * ca.cos(th), ca.cos(psi) * ca.cos(phi), 0),
        ca.horzcat(-ca.sin(th), ca.cos(th) * ca.sin(phi), ca.cos(th) * ca.cos(phi)))
    B = ca.DM(np.random.default_rng(0).normal(size=(6, nu)))
    vdot = (B @ u - p[0] * v - p[1] * v * ca.fabs(v)) / ca.DM([20, 30, 30, 2, 3, 3])
    f = ca.Function("f", [x, u, p], [ca.vertcat(R @ v[:3], v[3:] * ca.cos(th), vdot)])
    ocp = OCP(f, nx, nu, params=[1.0, 0.5], objective=Objective(time_weight=1.0, lagrange=lambda x, u: ca.sumsqr(u)),
              x_lb=-50, x_ub=50, u_lb=-1, u_ub=1, tf=(1, 60))
    ocp.fix_initial_state(np.zeros(nx)).add_terminal_state([0, 1], [5.0, 2.0], tol=0.01)
    nlp = DirectCollocation(intervals=100, scheme="radau", degree=3).transcribe(ocp)
    assert nlp.nw == 12 * 101 + 12 * 300 + 8 * 100 + 1


# --------------------------------------------------------------------------- objective pieces and overrides
def test_mayer_term_params_and_initial_state_override():
    # maximise the distance covered in a fixed time: u = u_max, x(tf) = u_max tf^2 / 2 + v0 tf
    x, u, p = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("p", 1)
    f = ca.Function("f", [x, u, p], [ca.vertcat(x[1], p[0] * u)])  # p = gain (m/s^2 per unit u)
    ocp = OCP(f, 2, 1, params=[1.0], objective=Objective(mayer=lambda tf, xf: -xf[0]), u_lb=-1, u_ub=1, tf=2.0)
    ocp.fix_initial_state([0.0, 0.0])
    nlp = DirectCollocation(intervals=6, scheme="legendre").transcribe(ocp)
    assert abs(nlp.solve().objective + 2.0) < 1e-6
    sol = nlp.solve(params=[3.0], x0=[0.0, 1.0])  # no rebuild needed
    assert abs(sol.x_mesh[-1, 0] - (3.0 * 2.0**2 / 2 + 1.0 * 2.0)) < 1e-6


def test_piecewise_constant_rate_penalty_value():
    w = 0.01
    ocp = min_energy_problem()
    ocp.objective.control_rate_weights = [w]
    sol = DirectCollocation(intervals=10, scheme="radau").solve(ocp)
    energy = np.sum(sol.u[:, 0] ** 2 * sol.h)  # exact integral of a piecewise-constant u^2
    penalty = w * np.sum(np.diff(sol.u[:, 0]) ** 2 / (0.5 * (sol.h[1:] + sol.h[:-1])))
    assert abs(sol.objective - (energy + penalty)) < 1e-9
    assert sol.objective > discrete_min_energy(10)  # the penalty smooths the control


@pytest.mark.parametrize("scheme", SCHEMES)
def test_actuator_transform_keeps_lagrange_term(scheme):
    # with a loose rate limit the actuator state can follow u = 6 - 12 t (rate -12) exactly
    ocp = with_actuator_states(min_energy_problem(), [0], -100.0, 100.0)
    sol = DirectCollocation(intervals=6, scheme=scheme).solve(ocp)
    assert sol.success and abs(sol.objective - 12.0) < 1e-7
    assert np.allclose(sol.u[:, 0], -12.0, atol=1e-6)


def test_verbose_mode_prints_ipopt_log(capfd):
    DirectCollocation(intervals=4, quiet=False, expand=True).solve(min_time_problem(1.0))
    out = capfd.readouterr().out
    assert "EXIT: Optimal Solution Found" in out


# --------------------------------------------------------------------------- structured derivatives
@pytest.mark.parametrize("scheme,controls", [("radau", "constant"), ("legendre", "continuous"),
                                             ("hermite-simpson", "continuous")])
def test_structured_derivatives_match_casadi_ad(scheme, controls):
    """The assembled Jacobian and Lagrangian Hessian equal CasADi's AD of the whole NLP,
    with a Lagrange term, path constraints at collocation and mesh points, a Mayer term,
    parameters and rate penalties."""
    ocp = rich_problem()
    mk = lambda d: DirectCollocation(intervals=5, scheme=scheme, controls=controls, derivatives=d).transcribe(ocp)  # noqa: E731
    a, b = mk("structured"), mk("casadi")
    assert (a.nw, a.ng) == (b.nw, b.ng)
    rng = np.random.default_rng(3)
    w = rng.normal(size=a.nw) * 0.3
    w[a.slices["tf"]] = 0.7
    P = np.array([1.3, 2.0])
    lf, lg = 0.9, rng.normal(size=a.ng)
    assert_derivatives_match_ad(a, b, w, P, lf, lg)
    assert np.isclose(float(a._J(w, P)), float(b._J(w, P)))


def test_structured_and_casadi_give_the_same_optimum():
    ocp = min_energy_problem()
    sa = DirectCollocation(intervals=8).solve(ocp)
    sb = DirectCollocation(intervals=8, derivatives="casadi").solve(ocp)
    assert sa.success and sb.success and abs(sa.objective - sb.objective) < 1e-9
    with pytest.raises(ValueError):
        DirectCollocation(derivatives="finite-differences")
