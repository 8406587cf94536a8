"""The per-stage final-time layout (``tf_layout='stage'``, issue 22): the same NLP optimum
with a banded KKT matrix, its structured derivatives equal to CasADi's AD."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ad_check import assert_derivatives_match_ad, rich_problem
from cyclo_ocp.ocp import OCP, DirectCollocation, Objective


def _min_time_double_integrator() -> OCP:
    """Rest-to-rest over 1 m with |u| <= 1: tf = 2 s."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], u)])
    ocp = OCP(f, 2, 1, objective=Objective.min_time(), u_lb=-1.0, u_ub=1.0, tf=(0.1, 50.0))
    return ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])


@pytest.mark.parametrize("controls", ["constant", "continuous"])
def test_stage_layout_structured_derivatives_match_casadi_ad(controls):
    """One tf copy per mesh point: the assembled Jacobian and Hessian (each point's cross
    term on its own interval's copy only) equal CasADi's AD of the whole NLP, and the
    Hessian couples a copy with its own interval's variables only (banded)."""
    ocp = rich_problem()
    mk = lambda d: DirectCollocation(intervals=5, controls=controls, derivatives=d,  # noqa: E731
                                     tf_layout="stage", jit=False).transcribe(ocp)
    a, b = mk("structured"), mk("casadi")
    assert a.stage_tf and (a.nw, a.ng) == (b.nw, b.ng)
    assert a.slices["tf"].stop - a.slices["tf"].start == a.N + 1
    rng = np.random.default_rng(5)
    w = rng.normal(size=a.nw) * 0.3
    w[a.slices["tf"]] = 0.7 + 0.05 * rng.normal(size=a.N + 1)  # copies apart: each interval's own one counts
    P = np.array([1.3, 2.0])
    lf, lg = 0.9, rng.normal(size=a.ng)
    Ha = assert_derivatives_match_ad(a, b, w, P, lf, lg)
    # the first copy meets interval 0's variables, never the last interval's collocation states
    r0 = a.slices["tf"].start
    m, nx = a.sch.n_colloc, a.nx
    last_xc = range(a.slices["xc"].start + (a.N - 1) * m * nx, a.slices["xc"].stop)
    H = ca.DM(Ha.sparsity(), 1).full()
    H = H + H.T  # IPOPT gets the upper triangle
    assert H[r0, a.slices["xc"].start:a.slices["xc"].start + m * nx].any()
    assert not any(H[j, r0] or H[r0, j] for j in last_xc)


def single_nw(ocp) -> int:
    return DirectCollocation(intervals=20, jit=False, coarse_intervals=None).transcribe(ocp).nw


def test_stage_layout_reaches_the_single_layout_optimum():
    """Minimum time double integrator (tf = 2 s exactly on the bang-bang optimum): both
    layouts, the coarse start included, reach the same optimum; a fixed final time keeps
    one tf variable; an unknown layout is refused."""
    ocp = _min_time_double_integrator()
    single = DirectCollocation(intervals=20, tol=1e-10, jit=False).solve(ocp)
    stage_nlp = DirectCollocation(intervals=20, tol=1e-10, jit=False, tf_layout="stage").transcribe(ocp)
    stage = stage_nlp.solve()
    assert single.success and stage.success
    assert stage.coarse_iterations > 0  # the coarse start ran on the stage layout too
    assert abs(stage.tf - 2.0) < 1e-6 and abs(stage.objective - single.objective) < 1e-7
    assert np.asarray(stage.lam_x).size == stage_nlp.nw == single_nw(ocp) + 20
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    fixed = OCP(ca.Function("f", [x, u], [ca.vertcat(x[1], u)]), 2, 1, objective=Objective.min_integral(lambda x, u: u**2), tf=1.0)
    fixed.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])
    nlp = DirectCollocation(intervals=6, tf_layout="stage", jit=False).transcribe(fixed)
    assert not nlp.stage_tf and nlp.slices["tf"].stop - nlp.slices["tf"].start == 1
    with pytest.raises(ValueError, match="tf_layout"):
        DirectCollocation(tf_layout="banded")


def test_state_bounds_on_mesh_points_only():
    """``state_bounds='mesh'`` frees the collocation states and keeps the mesh points'
    bounds: with a speed limit the bounded velocity touches it at mesh points, and the
    optimum is no worse than with every collocation state bounded (a looser NLP)."""
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    f = ca.Function("f", [x, u], [ca.vertcat(x[1], u)])

    def speed_limited():
        ocp = OCP(f, 2, 1, objective=Objective.min_time(), u_lb=-1.0, u_ub=1.0, tf=(0.1, 50.0),
                  x_lb=[-np.inf, -0.6], x_ub=[np.inf, 0.6])
        return ocp.fix_initial_state([0.0, 0.0]).add_terminal_state([0, 1], [1.0, 0.0])

    nlp_all = DirectCollocation(intervals=12, jit=False, tol=1e-10).transcribe(speed_limited())
    nlp_mesh = DirectCollocation(intervals=12, jit=False, tol=1e-10, state_bounds="mesh").transcribe(speed_limited())
    xc, xm = nlp_mesh.slices["xc"], nlp_mesh.slices["xm"]
    assert np.all(np.isinf(nlp_mesh.lbx[xc])) and np.all(np.isfinite(nlp_all.lbx[xc][1::2]))
    assert np.array_equal(nlp_mesh.lbx[xm], nlp_all.lbx[xm])
    a, b = nlp_all.solve(), nlp_mesh.solve()
    assert a.success and b.success
    # exact continuous optimum: accelerate to 0.6 m/s, cruise, brake: tf = 1/0.6 + 0.6 s
    assert abs(a.tf - (1 / 0.6 + 0.6)) < 0.05 and b.tf <= a.tf + 1e-9
    assert np.max(np.abs(b.x_mesh[:, 1])) <= 0.6 + 1e-7
    assert a.signature != b.signature  # multipliers of one are no full warm start of the other
    with pytest.raises(ValueError, match="state_bounds"):
        DirectCollocation(state_bounds="none")


def test_bench_set_overrides_reach_the_problem(monkeypatch):
    """``CYCLO_OCP_BENCH_SET`` applies --set overrides to the OCP bench cases' problem files."""
    from cyclo_ocp.benchmarks.ocp_cases import bench_sets, problem_setup

    monkeypatch.setenv("CYCLO_OCP_BENCH_SET", "ocp.mesh.tf_layout=stage; ocp.mesh.state_bounds=mesh")
    assert bench_sets() == ["ocp.mesh.tf_layout=stage", "ocp.mesh.state_bounds=mesh"]
    problem = problem_setup("heave_sp")[0]
    assert (problem.ocp.mesh.tf_layout, problem.ocp.mesh.state_bounds) == ("stage", "mesh")
