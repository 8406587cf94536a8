"""The public OCP API (cyclo_ocp.ocp): binding by name, time, free parameters, boundary
constraints, maximisation, errors in the user's terms, bounded continuous controls and
Solution look-ups. Each test has a known answer or an exact message."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ad_check import assert_derivatives_match_ad
from cyclo_ocp.ocp import (OCP, Constraint, DirectCollocation, Objective, SignatureError, TrajectoryGuess,
                           simulate_solution)
from cyclo_ocp.ocp.refine import resimulation_errors


def double_integrator(**kw) -> OCP:
    """x = [position, velocity], u = [acceleration] (all dimensionless)."""
    return OCP(lambda x, u: ca.vertcat(x[1], u[0]), nx=2, nu=1, state_names=["pos", "vel"],
               control_names=["acc"], **kw)


# --------------------------------------------------------------------------- binding by name
def test_callable_binds_by_name_not_position():
    ocp = double_integrator()
    ocp.add_path(Constraint(lambda t, x, u: x[0] - t, 0.0, 0.0, "follow"))
    ocp.add_path(Constraint(lambda u, tf, x, t: u[0] * 100 + x[1] * 10 + t + tf, -np.inf, np.inf, "shuffled"))
    h1, h2 = ocp.path_fns()
    args = dict(t=0.25, x=[3.0, 5.0], u=[7.0], p=np.zeros(0), tf=2.0)
    assert float(h1(*args.values())) == 3.0 - 0.25
    assert float(h2(*args.values())) == 700 + 50 + 0.25 + 2.0
    # and the solve uses it: x' = u, x(0) = 0, x(t) >= t on [0, 1], min int u^2 -> x = t, J = 1
    # (Cauchy-Schwarz: x(1) >= 1 needs int u^2 >= 1)
    ocp = OCP(lambda u: u[0], nx=1, nu=1, tf=1.0, objective=Objective.min_integral(lambda u: u[0] ** 2))
    ocp.fix_initial_state([0.0]).add_path(Constraint(lambda u, x, t: x[0] - t, 0.0, np.inf, "ahead_of_clock"))
    sol = DirectCollocation(intervals=5, controls="continuous").solve(ocp)
    assert sol.success and abs(sol.objective - 1.0) < 1e-7
    # (>= within IPOPT's default bound relaxation, 1e-8)
    assert np.all(sol.value(lambda t, x: x[0] - t) >= -1e-8) and abs(sol.x_mesh[-1, 0] - 1.0) < 1e-7


def test_casadi_function_bound_by_input_names_and_legacy_positions():
    x, u, t = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("t")
    named = ca.Function("f", [u, t, x], [ca.vertcat(x[1], u[0] * t)], ["u", "t", "x"], ["xdot"])
    legacy = ca.Function("f", [x, u], [ca.vertcat(x[1], u[0])])  # inputs i0, i1 -> (x, u)
    for fn, expected in ((named, [5.0, 7.0 * 0.5]), (legacy, [5.0, 7.0])):
        F = OCP(fn, 2, 1).dynamics_fn()
        assert np.allclose(np.array(F(0.5, [3.0, 5.0], [7.0], np.zeros(0), 1.0)).ravel(), expected)
    bad = ca.Function("f", [x, u], [ca.vertcat(x[1], u[0])], ["state", "control"], ["xdot"])
    with pytest.raises(SignatureError, match=r"inputs named \['state', 'control'\].*t, x, u, p, tf"):
        OCP(bad, 2, 1).dynamics_fn()


# --------------------------------------------------------------------------- errors in the user's terms
def test_unknown_argument_name_lists_the_allowed_ones():
    with pytest.raises(SignatureError, match=r"argument 'v'.*allowed argument names are: t, x, u, p, tf"):
        OCP(lambda x, v: x, 2, 1).dynamics_fn()
    with pytest.raises(SignatureError, match=r"'state'.*the state is called 'x'"):
        OCP(lambda state, u: state, 2, 1).dynamics_fn()


def test_ambiguous_argument_names_are_refused():
    ocp = double_integrator(objective=Objective(mayer=lambda x: x[0]))
    with pytest.raises(SignatureError, match=r"'x' is ambiguous at the boundaries: use 'x0'.*or 'xf'"):
        ocp.mayer_fn()
    ocp = double_integrator()
    ocp.add_boundary(Constraint(lambda t, xf: xf[0] - t, name="when"))
    with pytest.raises(SignatureError, match=r"boundary constraint 'when'.*'t' is ambiguous.*use 'tf'"):
        ocp.boundary_fns()
    with pytest.raises(SignatureError, match=r"takes \*args, which is ambiguous"):
        OCP(lambda *args: args[0], 2, 1).dynamics_fn()


def test_wrong_output_size_names_the_expected_shape():
    with pytest.raises(ValueError, match=r"dynamics: .* returned 3 value\(s\); expected shape \(nx = 2,\)"):
        DirectCollocation(intervals=4).transcribe(OCP(lambda x, u: ca.vertcat(x, u), 2, 1))
    ocp = double_integrator(objective=Objective(lagrange=lambda x: x))
    with pytest.raises(ValueError, match=r"Lagrange term: .* returned 2 value\(s\); expected shape \(1,\)"):
        ocp.lagrange_fn()
    ocp = double_integrator().add_boundary(Constraint(lambda xf: xf, [0, 1, 2], [0, 1, 2], "end"))
    with pytest.raises(ValueError, match=r"boundary constraint 'end' returns 2 value\(s\) but lb: expected 2 "
                                         r"values, got 3"):
        DirectCollocation(intervals=4).transcribe(ocp)


class ModelError(Exception):
    pass


def test_user_exceptions_are_reraised_as_themselves_with_the_function_name():
    def broken(x, u):
        return u * None  # a genuine bug inside the user's dynamics

    with pytest.raises(TypeError, match="unsupported operand") as err:
        OCP(broken, 2, 1).dynamics_fn()
    notes = "".join(getattr(err.value, "__notes__", []))
    assert "in the dynamics: " in notes and ".broken (" in notes and "test_ocp_api.py" in notes

    def custom(x, u):
        raise ModelError("table lookup out of range")

    ocp = double_integrator(objective=Objective.min_integral(custom))
    with pytest.raises(ModelError, match="table lookup out of range") as err:
        DirectCollocation(intervals=4).transcribe(ocp)
    assert "in the Lagrange term: " in "".join(err.value.__notes__)


def test_final_time_as_0d_array_and_bad_shapes():
    ocp = double_integrator(tf=np.array(2.0), objective=Objective(mayer=lambda xf: -xf[0]), u_lb=-1, u_ub=1)
    assert not ocp.free_time and ocp.tf == 2.0
    sol = DirectCollocation(intervals=4).solve(ocp.fix_initial_state([0, 0]))
    assert abs(sol.tf - 2.0) < 1e-15 and abs(sol.x_mesh[-1, 0] - 2.0) < 1e-8
    assert double_integrator(tf=np.array([1.0, 3.0])).tf_bounds() == (1.0, 3.0)
    with pytest.raises(ValueError, match=r"tf must be a number .* or a pair \(lb, ub\).*shape \(3,\)"):
        double_integrator(tf=np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match=r"free final time needs 0 <= lb <= ub; got tf = \(3, 1\)"):
        double_integrator(tf=(3.0, 1.0))


# --------------------------------------------------------------------------- time
def test_time_in_the_dynamics_with_free_final_time():
    # x' = t u, |u| <= 1, reach x = 2 as fast as possible: x(tf) = tf^2 / 2, tf = 2
    ocp = OCP(lambda t, u: t * u[0], nx=1, nu=1, tf=(0.5, 5.0), objective=Objective.min_time(), u_lb=-1, u_ub=1)
    ocp.fix_initial_state([0.0]).add_terminal_state([0], [2.0])
    exact = dict(tol=1e-12, ipopt_options={"bound_relax_factor": 0.0})  # active bounds: see docs/ocp_library.md
    sol = DirectCollocation(intervals=8, **exact).solve(ocp)
    assert sol.success and abs(sol.tf - 2.0) < 1e-9
    t = np.linspace(0, sol.tf, 7)
    assert np.allclose(sol.state_at(t)[:, 0], t**2 / 2, atol=1e-9)


def test_time_varying_tracking_cost():
    # x' = u, min int (x - sin t)^2 + 1e-3 (u - cos t)^2 dt: x = sin t is feasible and costs 0
    ocp = OCP(lambda u: u[0], nx=1, nu=1, tf=3.0,
              objective=Objective.min_integral(lambda t, x, u: (x[0] - ca.sin(t)) ** 2
                                               + 1e-3 * (u[0] - ca.cos(t)) ** 2))
    ocp.fix_initial_state([0.0])
    sol = DirectCollocation(intervals=12, controls="continuous", tol=1e-12).solve(ocp)
    t = np.linspace(0, 3, 31)
    assert sol.success and sol.objective < 1e-9
    assert np.max(np.abs(sol.state_at(t)[:, 0] - np.sin(t))) < 1e-4


# --------------------------------------------------------------------------- parameters, boundaries, maximise
def test_free_parameter_with_known_optimum():
    # rest to rest over a free distance p in 1 s: int u^2 = 12 p^2; add 12 (p - 1)^2:
    # J(p) = 12 p^2 + 12 (p - 1)^2 is least at p = 1/2, J = 6
    ocp = double_integrator(tf=1.0, params=[0.9, 7.0], param_names=["distance", "unused"],
                            objective=Objective(lagrange=lambda u: u[0] ** 2, mayer=lambda p: 12 * (p[0] - 1) ** 2))
    ocp.free_parameter("distance", lb=0.0, ub=2.0)
    ocp.fix_initial_state([0.0, 0.0])
    ocp.add_boundary(Constraint(lambda xf, p: ca.vertcat(xf[0] - p[0], xf[1]), 0.0, 0.0, "arrive"))
    sol = DirectCollocation(intervals=6, controls="continuous").solve(ocp)
    assert sol.success
    assert abs(sol.param("distance") - 0.5) < 1e-8 and sol.param("unused") == 7.0
    assert abs(sol.objective - 6.0) < 1e-8
    assert abs(sol.value(lambda xf: xf[0]) - 0.5) < 1e-8
    # the fixed entry is an NLP parameter: a new value needs no rebuild; the free one gets a new guess
    assert list(ocp.free_params) == [0] and list(ocp.fixed_params) == [1]


def test_free_parameter_in_the_dynamics_and_structured_derivatives():
    # x' = k u with a free gain k in [0.5, 2], |u| <= 1, reach x = 1 in min time + 0.5 k:
    # tf = 1 / k, J = 1/k + k/2 is least at k = sqrt(2)
    ocp = OCP(lambda x, u, p: p[0] * u[0], nx=1, nu=1, params=[1.0], p_lb=[0.5], p_ub=[2.0],
              tf=(0.1, 5.0), objective=Objective(time_weight=1.0, mayer=lambda p: 0.5 * p[0]), u_lb=-1, u_ub=1)
    ocp.fix_initial_state([0.0]).add_terminal_state([0], [1.0])
    sol = DirectCollocation(intervals=4, tol=1e-12, ipopt_options={"bound_relax_factor": 0.0}).solve(ocp)
    assert sol.success and abs(sol.p[0] - np.sqrt(2)) < 1e-7 and abs(sol.objective - np.sqrt(2)) < 1e-9


def test_general_boundary_constraint_on_x0_and_tf():
    # periodicity-like: x(0) free, x(tf) = x(0) + 1, tf free with tf = 2 x(0); min int u^2
    # u is constant 1 / tf, J = 1 / tf, so the largest tf wins: tf = 4, x(0) = 2
    ocp = OCP(lambda u: u[0], nx=1, nu=1, tf=(0.5, 4.0), objective=Objective.min_integral(lambda u: u[0] ** 2),
              x_lb=[-10], x_ub=[10])
    ocp.add_boundary(Constraint(lambda x0, xf, tf: ca.vertcat(xf[0] - x0[0] - 1.0, tf - 2 * x0[0]), 0.0, 0.0, "link"))
    sol = DirectCollocation(intervals=4).solve(ocp)
    assert sol.success and abs(sol.tf - 4.0) < 1e-7 and abs(sol.x_mesh[0, 0] - 2.0) < 1e-7
    assert abs(sol.objective - 0.25) < 1e-8


def test_maximise_reports_the_maximised_value():
    ocp = double_integrator(tf=2.0, u_lb=-1, u_ub=1, objective=Objective.maximise(mayer=lambda xf: xf[0]))
    ocp.fix_initial_state([0.0, 0.0])
    for derivatives in ("structured", "casadi"):
        sol = DirectCollocation(intervals=4, derivatives=derivatives).solve(ocp)
        assert sol.success and abs(sol.objective - 2.0) < 1e-8  # tf^2 / 2, positive
        assert np.allclose(sol.u[:, 0], 1.0, atol=1e-6)


def test_structured_derivatives_with_time_free_parameters_and_boundaries():
    """The assembled Jacobian and Hessian equal CasADi's AD with t, tf and a free parameter in
    every point function, boundary constraints and a Mayer term on (tf, x0, xf, p)."""
    f = lambda t, x, u, p, tf: ca.vertcat(x[1] * ca.cos(x[2] * t), p[0] * u[0] - x[1] ** 2 * p[1],  # noqa: E731
                                          u[1] * x[1] + t / tf)
    ocp = OCP(f, 3, 2, params=[1.3, 0.7], p_lb=[0.5, 0.7], p_ub=[3.0, 0.7], u_lb=-1, u_ub=1, tf=(0.5, 5.0),
              objective=Objective(time_weight=0.5, lagrange=lambda t, u, x, p: u[0] ** 2 * p[0] + ca.sin(x[2] * t),
                                  mayer=lambda tf, x0, xf, p: xf[0] ** 2 * tf + x0[1] * p[0],
                                  control_rate_weights=[0.1, 0.2], sense="max"))
    ocp.add_path(Constraint(lambda t, x, p: x[0] * t + p[0] * x[2], -2.0, 2.0, "mixed"))
    ocp.add_boundary(Constraint(lambda x0, xf, p, tf: ca.vertcat(xf[0] - p[0] * x0[1], tf * x0[0]), 0.0, 0.0, "b"))
    for scheme, controls in (("radau", "continuous"), ("legendre", "constant"), ("hermite-simpson", "continuous")):
        mk = lambda d: DirectCollocation(intervals=4, scheme=scheme, controls=controls,  # noqa: E731
                                         derivatives=d).transcribe(ocp)
        a, b = mk("structured"), mk("casadi")
        assert (a.nw, a.ng) == (b.nw, b.ng) and a.slices["p"] == slice(a.nw - 1, a.nw)
        rng = np.random.default_rng(5)
        w = rng.normal(size=a.nw) * 0.3
        w[a.slices["tf"]] = 0.7
        P = np.array([0.7, 2.0])
        lf, lg = 0.9, rng.normal(size=a.ng)
        assert_derivatives_match_ad(a, b, w, P, lf, lg)
        assert np.isclose(float(a._J(w, P)), float(b._J(w, P)))


# --------------------------------------------------------------------------- continuous controls keep their bounds
def test_bang_bang_with_continuous_controls_never_exceeds_its_bounds():
    # min-time rest to rest over 1 with |u| <= 1: the switch at tf/2 = 1 lies inside an
    # interval for N = 7, where an interpolating polynomial would overshoot
    ocp = double_integrator(tf=(0.5, 5.0), objective=Objective.min_time(), u_lb=-1.0, u_ub=1.0)
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    sol = DirectCollocation(intervals=7, controls="continuous").solve(ocp)
    assert sol.success and abs(sol.tf - 2.0) < 0.02
    sim = simulate_solution(sol, ocp, points_per_interval=50)
    assert sim.u.shape == (7 * 50 + 1, 1)
    assert sim.u.max() <= 1.0 + 1e-12 and sim.u.min() >= -1.0 - 1e-12
    assert np.allclose(sim.u, sol.control_at(sim.t))  # the re-simulated plant got exactly these
    assert np.all(np.abs(sol.u) <= 1.0 + 1e-12)  # every Bernstein coefficient inside the bounds
    # the re-simulated track is the collocated one (to the discretisation error) and ends at the target
    assert sim.max_error < 1e-3 and np.allclose(sim.x[-1], [1.0, 0.0], atol=1e-3)
    assert resimulation_errors(sol, ocp).max() < 1e-3


def test_piecewise_linear_controls_and_degree_check():
    # u = 6 - 12 t is linear: control_degree = 1 holds the exact min-energy optimum (J = 12)
    ocp = double_integrator(tf=1.0, objective=Objective.min_integral(lambda u: u[0] ** 2))
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    sol = DirectCollocation(intervals=3, controls="continuous", control_degree=1).solve(ocp)
    assert sol.success and abs(sol.objective - 12.0) < 1e-8 and sol.u.shape == (3, 2, 1)
    with pytest.raises(ValueError, match=r"control_degree must be between 1 and 2 for radau degree 3; got 3"):
        DirectCollocation(controls="continuous", control_degree=3)


# --------------------------------------------------------------------------- Solution look-ups
def test_solution_lookups_by_name_and_value_of_expressions():
    ocp = double_integrator(tf=1.0, objective=Objective.min_integral(lambda u: u[0] ** 2))
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    sol = DirectCollocation(intervals=4, controls="continuous").solve(ocp)
    t = np.linspace(0, 1, 5)
    assert np.allclose(sol.state("pos", t), 3 * t**2 - 2 * t**3, atol=1e-10)
    assert np.allclose(sol.state("vel"), sol.x[:, 1])
    assert np.allclose(sol.control("acc", t), 6 - 12 * t, atol=1e-8)
    # an expression of the path (energy rate), of the boundaries, at one time and everywhere
    assert np.allclose(sol.value(lambda x, u: u[0] * x[1], t), (6 - 12 * t) * (6 * t - 6 * t**2), atol=1e-8)
    assert sol.value(lambda t, x: x[0] - t).shape == sol.t.shape
    assert abs(sol.value(lambda x, t: x[1], 0.5) - 1.5) < 1e-9
    assert np.allclose(sol.value(lambda x0, xf: ca.vertcat(xf[0] - x0[0], xf[1])), [1.0, 0.0], atol=1e-10)
    with pytest.raises(KeyError, match=r"no state named 'speed'; states: \['pos', 'vel'\]"):
        sol.state("speed")
    with pytest.raises(KeyError, match="no control named 'thrust'"):
        sol.control("thrust")


def test_solution_roundtrip_keeps_parameters_and_basis(tmp_path):
    ocp = double_integrator(tf=1.0, params=[0.3], p_lb=[0.0], p_ub=[1.0], param_names=["d"],
                            objective=Objective(lagrange=lambda u: u[0] ** 2, mayer=lambda p: 12 * (p[0] - 1) ** 2))
    ocp.fix_initial_state([0.0, 0.0]).add_boundary(Constraint(lambda xf, p: ca.vertcat(xf[0] - p[0], xf[1]), 0, 0))
    nlp = DirectCollocation(intervals=4, controls="continuous").transcribe(ocp)
    sol = nlp.solve(TrajectoryGuess.linear([0, 0], [0.3, 0], 1.0, p=[0.3]))
    sol.save(tmp_path / "s.json")
    from cyclo_ocp.ocp import Solution

    back = Solution.load(tmp_path / "s.json")
    assert back.param("d") == sol.param("d") and back.control_basis == "bernstein"
    t = np.linspace(0, 1, 13)
    assert np.array_equal(back.control_at(t), sol.control_at(t))
    warm = nlp.solve(back)  # identical NLP: primal-dual warm start, parameters included
    assert warm.success and warm.iterations <= 3 and abs(warm.param("d") - 0.5) < 1e-8


# --------------------------------------------------------------------------- issue 19: flown controls, status, labels
def test_affine_control_constraint_holds_between_the_nodes_with_continuous_controls():
    # the bang-bang rest-to-rest of the test above with u <= 1 as a path constraint: affine
    # in u alone, it is imposed on the Bernstein coefficients, so it holds at every time
    ocp = double_integrator(tf=(0.5, 5.0), objective=Objective.min_time(), u_lb=-1.0)
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    ocp.add_path(Constraint(lambda u: 2.0 * u[0] + 1.0, -np.inf, 3.0, "2 acc + 1 <= 3"))
    sol = DirectCollocation(intervals=7, controls="continuous").solve(ocp)
    assert sol.success and abs(sol.tf - 2.0) < 0.02
    t = np.linspace(0.0, sol.tf, 7001)
    assert np.max(sol.control_at(t)) <= 1.0 + 1e-9 and np.all(sol.u <= 1.0 + 1e-9)
    assert sol.path_violations == {"2 acc + 1 <= 3": sol.path_violation_max} and sol.path_violation_max < 1e-8


def test_acceptable_level_is_not_success_unless_allowed():
    # acceptable tolerances that any iterate meets and a tol that none can: IPOPT stops
    # with Solved_To_Acceptable_Level after acceptable_iter iterations
    ocp = double_integrator(tf=1.0, objective=Objective.min_integral(lambda u: u[0] ** 2))
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    loose = {"acceptable_iter": 1, "acceptable_tol": 1e20, "acceptable_constr_viol_tol": 1e20,
             "acceptable_dual_inf_tol": 1e20, "acceptable_compl_inf_tol": 1e20, "acceptable_obj_change_tol": 1e20}
    for allow in (False, True):
        sol = DirectCollocation(intervals=4, tol=1e-30, ipopt_options=loose, accept_acceptable=allow).solve(ocp)
        assert sol.status == "Solved_To_Acceptable_Level" and sol.success is allow
    assert DirectCollocation(intervals=4).solve(ocp).success  # Solve_Succeeded is


def test_constraint_labels_with_any_characters():
    # labels that are no CasADi names (and two that sanitise alike) are kept for the reports
    labels = ["u<=1", "u>=1", "speed limit (m/s)", "__x__", "null", "9 lives", "höhe ≤ 2"]
    ocp = double_integrator(tf=1.0, objective=Objective.min_integral(lambda u: u[0] ** 2))
    ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    for i, label in enumerate(labels):  # |v| peaks at 1.5 unconstrained: the first is active
        ocp.add_path(Constraint(lambda x: x[1] ** 2, -np.inf, 1.4**2 + i, label))
        ocp.add_boundary(Constraint(lambda xf: xf[0], -np.inf, 1.0 + i, label))
    sol = DirectCollocation(intervals=4).solve(ocp)
    assert sol.success and list(sol.path_violations) == labels
    assert abs(np.max(sol.x_mesh[:, 1]) - 1.4) < 1e-6  # the first one is active (and named in messages)


def test_empty_initial_box_and_tf_guess_outside_its_bounds_are_errors_naming_them():
    with pytest.raises(ValueError, match=r"initial state 'vel': the box is empty: x0 in \[2, 2\] within the state "
                                         r"bounds \[-1, 1\]"):
        double_integrator(x_lb=[-np.inf, -1.0], x_ub=[np.inf, 1.0]).fix_initial_state([0.0, 2.0])
    with pytest.raises(ValueError, match=r"initial state 'pos': the box is empty: x0 in \[1, 0\]"):
        double_integrator(x0_lb=[1.0, 0.0], x0_ub=[0.0, 0.0])
    with pytest.raises(ValueError, match=r"tf_guess = 3 s is outside the tf bounds \[1, 2\] s"):
        double_integrator(tf=(1.0, 2.0), tf_guess=3.0)
    with pytest.raises(ValueError, match=r"tf_guess = 3 s is outside the fixed tf = 2 s"):
        double_integrator(tf=2.0, tf_guess=3.0)
    ocp = double_integrator(tf=(1.0, 2.0), tf_guess=1.5)
    ocp.tf_guess = 0.5  # set later: still refused when it is used, not clipped
    with pytest.raises(ValueError, match="tf_guess = 0.5 s is outside"):
        ocp.tf_initial()
