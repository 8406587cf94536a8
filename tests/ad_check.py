"""Shared by the transcription tests: a small problem that touches every term, and the check
that a transcription's structured derivatives equal CasADi's AD of the same NLP."""

from __future__ import annotations

import casadi as ca
import numpy as np

from cyclo_ocp.ocp import OCP, Objective, ellipse_keep_out


def rich_problem() -> OCP:
    """Free tf, a Lagrange term, a Mayer term, a parameter, a path constraint, rate penalties."""
    x, u, p = ca.SX.sym("x", 3), ca.SX.sym("u", 2), ca.SX.sym("p", 1)
    f = ca.Function("f", [x, u, p], [ca.vertcat(x[1] * ca.cos(x[2]), p[0] * u[0] - x[1] ** 2, u[1] * x[1])])
    ocp = OCP(f, 3, 2, params=[1.3],
              objective=Objective(time_weight=0.5, lagrange=lambda x, u: u[0] ** 2 + ca.sin(x[2]) * u[1] ** 2,
                                  mayer=lambda tf, xf: xf[0] ** 2 * tf, control_rate_weights=[0.1, 0.2]),
              u_lb=-1, u_ub=1, tf=(0.5, 5.0))
    ocp.fix_initial_state([0.0, 0.1, 0.2]).add_terminal_state([0, 1], [1.0, 0.0])
    return ocp.add_path(ellipse_keep_out(3, 2, 0, 2, (0.5, 0.0), (0.1, 0.2)))


def assert_derivatives_match_ad(a, b, w, P, lf: float, lg) -> ca.DM:
    """Constraints, their Jacobian and the Lagrangian Hessian of the structured transcription
    ``a`` equal those of ``b`` (derivatives='casadi') at (w, P, lf, lg); returns a's Hessian."""
    sb = b._solver(False)
    ga, Ja = a._deriv_opts["jac_g"](w, P)
    gb, Jb = sb.get_function("nlp_jac_g")(w, P)
    assert np.allclose(np.array(ga), np.array(gb), atol=1e-12)
    assert np.allclose(Ja.full(), Jb.full(), atol=1e-10)
    Ha = a._deriv_opts["hess_lag"](w, P, lf, lg)
    Hb = sb.get_function("nlp_hess_l")(w, P, lf, lg)
    assert np.allclose(Ha.full(), Hb.full(), atol=1e-9)
    return Ha
