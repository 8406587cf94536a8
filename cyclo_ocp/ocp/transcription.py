"""Direct collocation transcription of an :class:`~cyclo_ocp.ocp.problem.OCP` (the method says HOW).

Construction
------------
Default (``derivatives='structured'``, :meth:`CollocationNLP._build_structured`): the model
functions enter only through mapped per-point SX functions; the NLP Jacobian and the
Lagrangian Hessian are assembled by the chain rule from per-point Jacobians/Hessians
(passed to IPOPT as ``jac_g`` / ``hess_lag``), so derivative cost is (points x one point)
and the build does not expand the NLP. Measured on explorer_cp heave, N = 30: build 36 s
-> 2 s, 219 -> 102 ms per iteration (VM); ``jit=True`` compiles the point functions with gcc
(cached on disk). The former construction below remains as ``derivatives='casadi'``:

One SX function describes a single interval (collocation defects, interval-end state,
Lagrange quadrature, path constraints, control-polynomial ends) with all scaling applied
inside it. That function is ``map``-ped over the N intervals and glued together with a
few MX operations, so the expression graph holds one map node per block instead of N
inlined copies. Measured for a 12-state, 8-control model at N = 100, Radau degree 3
(5613 variables, 4802 constraints, 2 shared cores): build 0.2-0.3 s; 26 IPOPT iterations
1.2 s of which 0.55 s in function evaluations. With SX decision variables the map is
inlined and the symbolic Jacobian/Hessian generation alone takes > 1 s at that size;
``expand=True`` gives that fully-SX NLP: build 1.8 s, but evaluations are ~6x faster
(0.09 s, total 0.75 s) - worth it for long solves, not for quick mesh-refinement rounds.

Time is ``t = tf * tau`` with tf a (possibly fixed) decision variable; interval k spans
``tf * [c_k, c_k + m_k]`` with mesh fractions m_k summing to 1.

Controls
--------
``controls='constant'`` (default): one value per interval; forward re-simulation must hold
it (zero-order hold) over the interval, right-continuous at mesh points.
``controls='continuous'``: values at the scheme's control nodes (the collocation points
for Radau/Gauss, [0, 1/2, 1] for Hermite-Simpson); within an interval u(t) is the Lagrange
polynomial through those values (degree K-1, resp. quadratic as in Kelly 2017), and the
interval polynomials are constrained to join continuously at mesh points. Re-simulate
with :meth:`Solution.control_at`, which evaluates exactly that polynomial. Bounds hold at
the nodes; the polynomial may overshoot slightly in between.
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, replace
from typing import Callable

import casadi as ca
import numpy as np

from .collocation import lagrange_basis_derivative, make_scheme, normalize_mesh, uniform_mesh
from .jit import maybe_jit
from .problem import OCP, _box_scale, _vec
from .solution import Solution, TrajectoryGuess, interp_columns

CONTROL_MODES = ("constant", "continuous")
DERIVATIVE_MODES = ("structured", "casadi")


# =========================================================================== progress callback
class _IterationCallback(ca.Callback):
    """IPOPT intermediate callback: calls ``fn(iteration, objective, max_violation)``."""

    def __init__(self, nw: int, ng: int, npar: int, fn: Callable, obj_scale_ref: list, bounds_ref: list):
        ca.Callback.__init__(self)
        self._n = {"x": nw, "lam_x": nw, "g": ng, "lam_g": ng, "f": 1, "lam_p": npar}
        self._fn, self._obj, self._bounds, self.iteration = fn, obj_scale_ref, bounds_ref, 0
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._n[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        g = np.asarray(arg[2]).ravel()
        lbg, ubg = self._bounds[0]
        viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg]))) if g.size else 0.0
        self._fn(self.iteration, float(arg[1]) * self._obj[0], viol)
        self.iteration += 1
        return [0]


# =========================================================================== method
@dataclass
class DirectCollocation:
    """Direct collocation method (the HOW): mesh, scheme, control parametrisation, solver.

    Parameters
    ----------
    intervals : int
        Number of uniform intervals N (ignored when ``mesh`` is given).
    scheme : str
        ``'radau'`` (default), ``'legendre'`` or ``'hermite-simpson'``.
    degree : int
        Collocation degree K for Radau/Gauss (default 3).
    mesh : array_like, optional
        Mesh fractions (positive, sum to 1); overrides ``intervals``.
    controls : str
        ``'constant'`` (piecewise constant, default) or ``'continuous'``.
    expand : bool
        Only for ``derivatives='casadi'``: expand the NLP to SX before solving (slower
        build, faster iterations). The structured derivatives are SX already.
    derivatives : str
        ``'structured'`` (default): first and second derivatives are assembled from
        per-point SX Jacobians/Hessians of the model functions (see the module docstring);
        ``'casadi'``: CasADi's automatic derivatives of the whole NLP (the former method).
    jit : bool
        Compile the per-point model functions and their derivatives to C with the system
        compiler (``cc``/``gcc``), cached on disk by a hash of the generated code
        (:data:`JIT_CACHE`); falls back to the CasADi VM when compilation fails.
    threads : int
        Evaluate the per-point functions with this many threads (CasADi ``map`` with
        ``'thread'``); 1 = serial.
    quiet : bool
        IPOPT ``print_level`` 0 when True, 5 otherwise.
    tol : float
        IPOPT ``tol``.
    max_iter : int
    ipopt_options : dict, optional
        Extra IPOPT options (without the ``ipopt.`` prefix), override the defaults.
    progress : callable, optional
        ``progress(iteration, objective, max_violation)`` called every IPOPT iteration.
    """

    intervals: int = 50
    scheme: str = "radau"
    degree: int | None = 3
    mesh: object = None
    controls: str = "constant"
    expand: bool = False
    quiet: bool = True
    tol: float = 1e-8
    max_iter: int = 3000
    ipopt_options: dict | None = None
    progress: Callable | None = None
    derivatives: str = "structured"
    jit: bool = False
    threads: int = 1

    def __post_init__(self):
        if self.derivatives not in DERIVATIVE_MODES:
            raise ValueError(f"derivatives must be one of {DERIVATIVE_MODES}")
        self.collocation = make_scheme(self.scheme, self.degree)
        self.scheme, self.degree = self.collocation.name, self.collocation.degree
        self.mesh = uniform_mesh(self.intervals) if self.mesh is None else normalize_mesh(self.mesh)
        self.intervals = int(self.mesh.size)
        if self.controls not in CONTROL_MODES:
            raise ValueError(f"controls must be one of {CONTROL_MODES}")
        if self.controls == "continuous" and self.collocation.unodes.size < 2:
            # a degree-0 control polynomial joined continuously would be one global constant
            raise ValueError("continuous controls need at least 2 control nodes (degree >= 2)")

    def with_mesh(self, mesh) -> "DirectCollocation":
        """Same method on another mesh (e.g. from :func:`cyclo_ocp.ocp.refine.refine_mesh`)."""
        return replace(self, mesh=np.asarray(mesh, float), intervals=len(mesh))

    def transcribe(self, ocp: OCP) -> "CollocationNLP":
        """Build the NLP (and IPOPT solver) for ``ocp``."""
        return CollocationNLP(ocp, self)

    def solve(self, ocp: OCP, guess=None, **kwargs) -> Solution:
        """Transcribe and solve in one call; see :meth:`CollocationNLP.solve`."""
        return self.transcribe(ocp).solve(guess, **kwargs)

    def ipopt_dict(self, warm: bool = False) -> dict:
        """nlpsol options: exact Hessian, MUMPS, tolerance, verbosity, timing."""
        opts = {
            "hessian_approximation": "exact",
            "linear_solver": "mumps",
            "tol": self.tol,
            "max_iter": self.max_iter,
            "print_level": 0 if self.quiet else 5,
            "sb": "yes",
        }
        if warm:
            # Restart from a converged primal-dual point: keep the iterate inside the
            # bounds almost unchanged and start with a small barrier parameter.
            opts.update(warm_start_init_point="yes", warm_start_bound_push=1e-9,
                        warm_start_bound_frac=1e-9, warm_start_slack_bound_push=1e-9,
                        warm_start_slack_bound_frac=1e-9, warm_start_mult_bound_push=1e-9,
                        mu_init=1e-7)
        opts.update(self.ipopt_options or {})
        out = {"ipopt." + k: v for k, v in opts.items()}
        out.update(print_time=not self.quiet, record_time=True,
                   expand=self.expand and self.derivatives == "casadi")
        return out


# =========================================================================== the NLP
class CollocationNLP:
    """A transcribed OCP: decision-vector layout, bounds, and IPOPT solvers.

    Decision variables are stored scaled (``x / s_x``, ``u / s_u``, ``tf / s_t``) in the
    order [mesh states (nx, N+1) | collocation states (nx, m N) | controls | tf]; defects
    are divided by the state scale, path/terminal constraints by their own scale, the
    objective by ``obj_scale`` (an NLP parameter, chosen per solve).
    """

    def __init__(self, ocp: OCP, method: DirectCollocation):
        t0 = time.perf_counter()
        self.ocp, self.method, self.sch = ocp, method, method.collocation
        self.mesh = method.mesh
        self.N, self.nx, self.nu, self.npar = method.intervals, ocp.nx, ocp.nu, ocp.n_params
        self.continuous = method.controls == "continuous"
        sc = ocp.resolved_scaling()
        self.sx, self.su, self.st, self.obj_scale_user = sc.x, sc.u, sc.t, sc.objective
        self._f = ocp.dynamics_function()
        self._L = ocp.lagrange_function()
        self._paths = ocp.path_functions()
        self._terms = ocp.terminal_functions()
        self._path_bounds = [self._constraint_bounds(c, h.numel_out(0)) for c, h in zip(ocp.path, self._paths)]
        self._term_bounds = [self._constraint_bounds(c, g.numel_out(0)) for c, g in zip(ocp.terminal, self._terms)]
        self.nh = sum(h.numel_out(0) for h in self._paths)
        self._layout()
        if method.derivatives == "structured":
            self._build_structured()
        else:
            self._build()
            self._deriv_opts = {}
        self._bounds()
        self._solvers = {}
        self._bounds_ref, self._obj_ref = [(self.lbg, self.ubg)], [1.0]
        self._callback = None
        if method.progress is not None:
            self._callback = _IterationCallback(self.nw, self.ng, self.npar + 1, method.progress,
                                                self._obj_ref, self._bounds_ref)
        self._solver(warm=False)
        self.build_time = time.perf_counter() - t0

    # ---- layout --------------------------------------------------------------------
    def _layout(self):
        N, nx, nu, m = self.N, self.nx, self.nu, self.sch.n_colloc
        self.n_un = self.sch.unodes.size if self.continuous else 1
        sizes = [("xm", nx * (N + 1)), ("xc", nx * m * N), ("u", nu * self.n_un * N), ("tf", 1)]
        self.slices, i = {}, 0
        for name, n in sizes:
            self.slices[name] = slice(i, i + n)
            i += n
        self.nw = i
        c = np.concatenate([[0.0], np.cumsum(self.mesh)])
        c[-1] = 1.0
        self.cmesh = c  # normalised mesh times in [0, 1]
        self.mesh_path_points = np.array([0]) if self.sch.end_is_node else np.arange(N + 1)

    def _constraint_bounds(self, con, n):
        lb, ub = _vec(con.lb, n, 0.0), _vec(con.ub, n, 0.0)
        if np.any(lb > ub):
            raise ValueError(f"constraint {con.name!r}: lb > ub")
        scale = _box_scale(lb, ub) if con.scale is None else _vec(con.scale, n, 1.0)
        return lb, ub, scale

    def signature(self, obj_scale: float) -> str:
        """Hash of everything the multipliers depend on (layout and scaling)."""
        key = repr((self.sch.name, self.sch.degree, self.method.controls, self.nx, self.nu, self.nw, self.ng,
                    np.round(self.mesh, 14).tolist(), self.sx.tolist(), self.su.tolist(), self.st, obj_scale))
        return hashlib.sha1(key.encode()).hexdigest()[:16]

    # ---- symbolic construction -------------------------------------------------------
    def _interval_function(self) -> ca.Function:
        """SX function of one interval with all scaling folded in."""
        sch, nx, nu, m, n_un = self.sch, self.nx, self.nu, self.sch.n_colloc, self.n_un
        sx, su = ca.DM(self.sx), ca.DM(self.su)
        x0s, Xcs = ca.SX.sym("x0", nx), ca.SX.sym("Xc", nx, m)
        Us, h, p = ca.SX.sym("U", nu, n_un), ca.SX.sym("h"), ca.SX.sym("p", self.npar)
        X = ca.horzcat(x0s, Xcs) * ca.repmat(sx, 1, m + 1)
        U = Us * ca.repmat(su, 1, n_un)
        n_f = sch.unodes.size
        Uf = U if self.continuous else ca.repmat(U, 1, n_f)  # control at every f node
        Xf = X[:, sch.f_index.tolist()]
        Fv = self._f.map(n_f)(Xf, Uf, p)
        defect = (X @ ca.DM(sch.A) - h * Fv @ ca.DM(sch.W[sch.f_index])) / ca.repmat(sx, 1, m)
        xend = (X @ ca.DM(sch.end)) / sx
        quad = ca.SX(0)
        if self._L is not None:
            Lv = self._L.map(n_f)(Xf, Uf, p)
            quad = self.ocp.objective.lagrange_weight * h * (Lv @ ca.DM(sch.quad[sch.f_index]))
        rate = ca.SX(0)
        w = _vec(self.ocp.objective.control_rate_weights, nu, 0.0)
        if self.continuous and np.any(w != 0):
            # exact int_0^h w * udot^2 dt of the degree n_un-1 control polynomial
            sq, wq = np.polynomial.legendre.leggauss(max(n_un, 1))
            dB = lagrange_basis_derivative(sch.unodes, (sq + 1) / 2)  # (q, n_un)
            dU = U @ ca.DM(dB.T) / h  # (nu, q) per second
            rate = ca.dot(ca.DM(w), (dU**2) @ ca.DM(wq / 2)) * h
        paths = []
        Up = Uf[:, sch.path_uindex.tolist()]
        for hfun, (_, _, s) in zip(self._paths, self._path_bounds):
            paths.append(hfun.map(m)(X[:, 1:], Up, p) / ca.repmat(ca.DM(s), 1, m))
        path = ca.vec(ca.vertcat(*paths)) if paths else ca.SX(0, 1)
        if self.continuous:
            u_start = (Us @ ca.DM(sch.control_weights([0.0])[0]))
            u_end = (Us @ ca.DM(sch.control_weights([1.0])[0]))
        else:
            u_start = u_end = Us
        return ca.Function("interval", [x0s, Xcs, Us, h, p],
                           [ca.vec(defect), xend, quad, rate, path, u_start, u_end],
                           ["x0", "Xc", "U", "h", "p"],
                           ["defect", "xend", "quad", "rate", "path", "u_start", "u_end"])

    def _point_path_function(self) -> ca.Function:
        xs, us, p = ca.SX.sym("x", self.nx), ca.SX.sym("u", self.nu), ca.SX.sym("p", self.npar)
        x, u = xs * ca.DM(self.sx), us * ca.DM(self.su)
        vals = [hf(x, u, p) / ca.DM(s) for hf, (_, _, s) in zip(self._paths, self._path_bounds)]
        return ca.Function("mesh_path", [xs, us, p], [ca.vertcat(*vals) if vals else ca.SX(0, 1)])

    def _terminal_function(self) -> ca.Function:
        """Scaled terminal constraints and unscaled Mayer cost (incl. time_weight * tf)."""
        xs, tfs, p = ca.SX.sym("xf", self.nx), ca.SX.sym("tf"), ca.SX.sym("p", self.npar)
        x, tf = xs * ca.DM(self.sx), tfs * self.st
        g = [gf(x, p) / ca.DM(s) for gf, (_, _, s) in zip(self._terms, self._term_bounds)]
        cost = self.ocp.objective.time_weight * tf
        M = self.ocp.mayer_function()
        if M is not None:
            cost = cost + M(tf, x, p)
        return ca.Function("terminal", [xs, tfs, p], [ca.vertcat(*g) if g else ca.SX(0, 1), cost])

    def _build(self):
        N, nx, nu, m, sl = self.N, self.nx, self.nu, self.sch.n_colloc, self.slices
        w = ca.MX.sym("w", self.nw)
        P = ca.MX.sym("P", self.npar + 1)  # [params, objective scale]
        p, obj_scale = P[: self.npar], P[self.npar]
        Xm = ca.reshape(w[sl["xm"]], nx, N + 1)
        Xc = ca.reshape(w[sl["xc"]], nx, m * N)
        U = ca.reshape(w[sl["u"]], nu, self.n_un * N)
        tf = w[sl["tf"]] * self.st
        h = tf * ca.DM(self.mesh).T  # (1, N) interval lengths in s

        F = self._interval_function()
        defect, xend, quad, rate, path, u_start, u_end = F.map(N)(Xm[:, :N], Xc, U, h, p)
        g = [ca.vec(defect), ca.vec(Xm[:, 1:] - xend)]
        kinds = [("defect", nx * m * N), ("continuity", nx * N)]
        if self.continuous and nu and N > 1:
            g.append(ca.vec(u_start[:, 1:] - u_end[:, :-1]))
            kinds.append(("control_continuity", nu * (N - 1)))
        if self.nh:
            g.append(ca.vec(path))
            kinds.append(("path", self.nh * m * N))
            pts = self.mesh_path_points
            Hm = self._point_path_function()
            u_pts = ca.horzcat(u_start, u_end[:, -1])[:, pts.tolist()]
            g.append(ca.vec(Hm.map(pts.size)(Xm[:, pts.tolist()], u_pts, p)))
            kinds.append(("path_mesh", self.nh * pts.size))
        G, cost_mayer = self._terminal_function()(Xm[:, N], w[sl["tf"]], p)
        if G.numel():
            g.append(G)
            kinds.append(("terminal", G.numel()))
        J = cost_mayer + ca.sum2(quad) + ca.sum2(rate)
        J = J + self._pwc_rate_penalty(U, tf)
        self.g_kinds = kinds
        self.ng = sum(n for _, n in kinds)
        self._w, self._P = w, P
        self._nlp = {"x": w, "p": P, "f": J / obj_scale, "g": ca.vertcat(*g)}
        self._J = ca.Function("J", [w, P], [J])
        self._f_map = self._f.map(N)  # numeric xdot at interval ends

    def _pwc_rate_penalty(self, U, tf):
        """sum_i w_i sum_k (du_ik)^2 / dt_k between consecutive piecewise-constant values."""
        w = _vec(self.ocp.objective.control_rate_weights, self.nu, 0.0)
        if self.continuous or self.N < 2 or not np.any(w != 0):
            return 0
        dU2 = (U[:, 1:] - U[:, :-1]) ** 2
        dt = tf * ca.DM(0.5 * (self.mesh[1:] + self.mesh[:-1])).T
        return ca.sum2(ca.DM(w * self.su**2).T @ dU2 / dt)

    # ---- structured derivatives --------------------------------------------------------
    def _build_structured(self):
        """NLP with derivatives assembled from per-point SX derivatives (see module docstring).

        The model functions only enter through "point sets": each point evaluates
        ``phi(x, u, p)`` (dynamics, Lagrange integrand, path constraints) at inputs that are
        a constant linear map ``S`` of the decision vector. Everything else (defects,
        quadrature, terminal set, Mayer, rate penalties) is an "outer" SX function
        ``G(w, Phi, P)``, linear in the point values ``Phi``. Then (chain rule)::

            jac g  = G_w + G_Phi  J_Phi  S
            hess L = L_ww + S' (sum_p mu_p' d2 phi_p) S + A + A',  A = L_wPhi J_Phi S

        with ``mu = dL/dPhi``. ``J_Phi`` and the point Hessians are block diagonal, computed
        by mapped SX functions of one point (12 + nu inputs for the vehicle), so their cost
        is linear in the number of points and independent of how the points are coupled.
        ``L_wPhi`` is non-zero only in the tf row (``h = tf * m_k`` multiplies f), so A
        needs one vector-Jacobian product per point.
        """
        N, nx, nu, m, sl, sch = self.N, self.nx, self.nu, self.sch.n_colloc, self.slices, self.sch
        n_un, n_f, npar = self.n_un, sch.unodes.size, self.npar
        method = self.method
        sx, su = ca.DM(self.sx), ca.DM(self.su)

        # --- point functions (physical units)
        xs, us, ps = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("p", npar)
        parts = [self._f(xs, us, ps)]
        nL = 0
        if self._L is not None:
            parts.append(self._L(xs, us, ps))
            nL = 1
        parts += [hf(xs, us, ps) for hf in self._paths]
        phi_colloc = ca.Function("phi_colloc", [xs, us, ps], [ca.vertcat(*parts)])
        nh = self.nh
        path_scale = ca.DM(np.concatenate([s for _, _, s in self._path_bounds])) if nh else ca.DM(0, 1)

        # --- SX decision vector, scaled pieces, point inputs as linear expressions of w
        w = ca.SX.sym("w", self.nw)
        P = ca.SX.sym("P", npar + 1)
        p, obj_scale = P[:npar], P[npar]
        Xm = ca.reshape(w[sl["xm"]], nx, N + 1)
        Xc = ca.reshape(w[sl["xc"]], nx, m * N)
        Us = ca.reshape(w[sl["u"]], nu, n_un * N)
        tfs = w[sl["tf"]]
        tf = tfs * self.st
        Xk = [ca.horzcat(Xm[:, k], Xc[:, k * m:(k + 1) * m]) * ca.repmat(sx, 1, m + 1) for k in range(N)]
        Usk = [Us[:, k * n_un:(k + 1) * n_un] for k in range(N)]
        Uk = [u_ * ca.repmat(su, 1, n_un) for u_ in Usk]
        Ufk = Uk if self.continuous else [ca.repmat(u_, 1, n_f) for u_ in Uk]
        fidx = sch.f_index.tolist()
        Zf = ca.horzcat(*[ca.vertcat(Xk[k][:, fidx], Ufk[k]) for k in range(N)])
        if self.continuous:
            cw0, cw1 = ca.DM(sch.control_weights([0.0])[0]), ca.DM(sch.control_weights([1.0])[0])
            us_start, us_end = [u_ @ cw0 for u_ in Usk], [u_ @ cw1 for u_ in Usk]
        else:
            us_start = us_end = Usk
        sets = [("colloc", phi_colloc, Zf)]
        pts = self.mesh_path_points
        if nh:
            u_all = ca.horzcat(*us_start, us_end[-1]) * ca.repmat(su, 1, N + 1)
            Zm = ca.vertcat(Xm[:, pts.tolist()] * ca.repmat(sx, 1, pts.size), u_all[:, pts.tolist()])
            psi = ca.Function("phi_mesh", [xs, us, ps], [ca.vertcat(*[hf(xs, us, ps) for hf in self._paths])])
            sets.append(("mesh", psi, Zm))
        Phis = [ca.SX.sym(f"Phi_{name}", fn.numel_out(0), Z.size2()) for name, fn, Z in sets]
        Smats = [ca.evalf(ca.jacobian(ca.vec(Z), w)) for _, _, Z in sets]

        # --- the outer function G(w, Phi, P) = [J / obj_scale; g]
        A, Wf = ca.DM(sch.A), ca.DM(sch.W[sch.f_index])
        end, quadw = ca.DM(sch.end), ca.DM(sch.quad[sch.f_index])
        lw = self.ocp.objective.lagrange_weight
        wr = _vec(self.ocp.objective.control_rate_weights, nu, 0.0)
        Phi = Phis[0]
        defects, conts, paths, J = [], [], [], 0
        for k in range(N):
            cols = list(range(k * n_f, (k + 1) * n_f))
            hk = tf * float(self.mesh[k])
            Fk = Phi[:nx, cols]
            defects.append(ca.vec((Xk[k] @ A - hk * Fk @ Wf) / ca.repmat(sx, 1, m)))
            conts.append(Xm[:, k + 1] - (Xk[k] @ end) / sx)
            if nL:
                J = J + lw * hk * (Phi[nx, cols] @ quadw)
            if self.continuous and np.any(wr != 0):
                sq, wq = np.polynomial.legendre.leggauss(max(n_un, 1))
                dB = lagrange_basis_derivative(sch.unodes, (sq + 1) / 2)
                dU = Uk[k] @ ca.DM(dB.T) / hk
                J = J + ca.dot(ca.DM(wr), (dU**2) @ ca.DM(wq / 2)) * hk
            if nh:
                pcols = [k * n_f + int(j) for j in sch.path_uindex]
                paths.append(ca.vec(Phi[nx + nL:, pcols] / ca.repmat(path_scale, 1, m)))
        g = [ca.vertcat(*defects), ca.vertcat(*conts)]
        kinds = [("defect", nx * m * N), ("continuity", nx * N)]
        if self.continuous and nu and N > 1:
            g.append(ca.vertcat(*[us_start[k] - us_end[k - 1] for k in range(1, N)]))
            kinds.append(("control_continuity", nu * (N - 1)))
        if nh:
            g.append(ca.vertcat(*paths))
            kinds.append(("path", nh * m * N))
            g.append(ca.vec(Phis[1] / ca.repmat(path_scale, 1, pts.size)))
            kinds.append(("path_mesh", nh * pts.size))
        Gt, cost_mayer = self._terminal_function()(Xm[:, N], tfs, p)
        if Gt.numel():
            g.append(Gt)
            kinds.append(("terminal", Gt.numel()))
        J = J + cost_mayer + self._pwc_rate_penalty(Us, tf)
        self.g_kinds = kinds
        self.ng = sum(n for _, n in kinds)
        G = ca.vertcat(J / obj_scale, *g)
        Phiv = [ca.vec(Ph) for Ph in Phis]
        # The objective sees the points only through the Lagrange integrand: give it its
        # own small point function so that f and grad f do not evaluate the dynamics.
        PhiL = ca.SX.sym("Phi_L", 1, N * n_f)
        J_of_L = ca.substitute(J, Phi[nx:nx + 1, :] if nL else ca.SX(0, 1), PhiL if nL else ca.SX(0, 1))
        if ca.depends_on(J_of_L, Phiv[0]) or (len(Phiv) > 1 and ca.depends_on(J_of_L, Phiv[1])):
            raise RuntimeError("internal: the objective depends on point values other than the Lagrange term")
        J_fn = ca.Function("nlp_objective", [w, P, PhiL], [ca.densify(J_of_L / obj_scale)])
        L_point = ca.Function("phi_lagrange", [xs, us, ps], [self._L(xs, us, ps) if nL else ca.SX(0)])

        # --- symbolic derivatives of the (cheap) outer function
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", self.ng)
        Lag = ca.dot(ca.vertcat(lam_f, lam_g), G)
        gw = ca.gradient(Lag, w)
        Lww = ca.jacobian(gw, w)
        Gw = ca.jacobian(G[1:], w)
        jac = Gw
        hess = Lww
        mus, nus, rows = [], [], []
        Jsyms, Hsyms, Vsyms, point_fns = [], [], [], []
        z = ca.vertcat(xs, us)
        for (name, fn, Z), Ph, Pv, S in zip(sets, Phis, Phiv, Smats):
            nphi, npt = Ph.shape
            phi = fn(xs, us, ps)
            # point derivative functions
            Jp = ca.jacobian(phi, z)
            mu = ca.SX.sym("mu", nphi)
            LPP = ca.jacobian(ca.gradient(Lag, Pv), Pv)
            if LPP.nnz():
                raise RuntimeError("internal: the outer NLP function must be linear in the point values")
            LwP = ca.jacobian(gw, Pv)
            r_idx = sorted(set(LwP.sparsity().row()))
            nr = len(r_idx)
            nu_sym = ca.SX.sym("nu", nphi, nr)
            Hp = ca.hessian(ca.dot(mu, phi), z)[0]
            Vp = ca.horzcat(*[ca.gradient(ca.dot(nu_sym[:, r], phi), z) for r in range(nr)]) if nr \
                else ca.SX(z.numel(), 0)
            fJ = ca.Function(f"{name}_jac", [xs, us, ps], [phi, Jp], {"cse": True})
            fH = ca.Function(f"{name}_hess", [xs, us, ps, mu, nu_sym], [phi, Hp, Vp], {"cse": True})
            point_fns.append((fn, fJ, fH))
            # assembly symbols (nonzeros of the mapped outputs, cast to block-diagonal)
            Jsym = ca.SX.sym(f"J_{name}", ca.repmat(Jp.sparsity(), 1, npt))
            Hsym = ca.SX.sym(f"H_{name}", ca.repmat(Hp.sparsity(), 1, npt))
            Vsym = ca.SX.sym(f"V_{name}", z.numel(), nr * npt)
            Jblk = ca.sparsity_cast(Jsym, ca.diagcat(*[Jp.sparsity()] * npt))
            Hblk = ca.sparsity_cast(Hsym, ca.diagcat(*[Hp.sparsity()] * npt))
            jac = jac + ca.mtimes([ca.jacobian(G[1:], Pv), Jblk, S])
            hess = hess + ca.mtimes([S.T, Hblk, S])
            for j, r in enumerate(r_idx):
                Arow = (S.T @ ca.vec(Vsym[:, j::nr])).T
                E = ca.DM(ca.Sparsity.triplet(self.nw, 1, [r], [0]), 1.0)
                hess = hess + E @ Arow + Arow.T @ E.T
            mus.append(ca.reshape(ca.gradient(Lag, Pv), nphi, npt))
            nus.append(ca.reshape(ca.vertcat(*[ca.reshape(LwP[r, :].T, nphi, npt) for r in r_idx]), nphi, nr * npt)
                       if nr else ca.SX(nphi, 0))
            Jsyms.append(Jsym)
            Hsyms.append(Hsym)
            Vsyms.append(Vsym)
            rows.append(nr)
        G_fn = ca.Function("nlp_outer", [w, P, *Phis], [G])
        jac_fn = ca.Function("nlp_jac_assembly", [w, P, *Phis, *Jsyms], [G[1:], jac])
        mu_fn = ca.Function("nlp_multipliers", [w, P, lam_f, lam_g], [*mus, *nus])
        hess_fn = ca.Function("nlp_hess_assembly", [w, P, lam_f, lam_g, *Phis, *Hsyms, *Vsyms], [ca.triu(hess)])

        # --- MX wrappers handed to IPOPT
        wm, Pm = ca.MX.sym("w", self.nw), ca.MX.sym("P", npar + 1)
        lfm, lgm = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        pm = Pm[:npar]
        nthreads = max(int(method.threads), 1)

        def mapped(fn, npt, jit=False):
            fn = maybe_jit(fn) if (jit and method.jit) else fn
            return fn.map(npt, "thread", nthreads) if nthreads > 1 else fn.map(npt)

        Zs = [ca.reshape(ca.mtimes(S, wm), nx + nu, S.size1() // (nx + nu)) for S in Smats]
        vals, jacs, mu_out = [], [], mu_fn(wm, Pm, lfm, lgm)
        hvals, hblocks, vblocks = [], [], []
        for i, ((fn, fJ, fH), Z) in enumerate(zip(point_fns, Zs)):
            npt = Z.size2()
            vals.append(mapped(fn, npt)(Z[:nx, :], Z[nx:, :], pm))
            phi_j, J_j = mapped(fJ, npt, jit=True)(Z[:nx, :], Z[nx:, :], pm)
            jacs.append((phi_j, J_j))
            phi_h, H_h, V_h = mapped(fH, npt, jit=True)(Z[:nx, :], Z[nx:, :], pm, mu_out[i], mu_out[len(sets) + i])
            hvals.append(phi_h)
            hblocks.append(H_h)
            vblocks.append(V_h)
        Gm = G_fn(wm, Pm, *vals)
        Lvals = mapped(L_point, Zs[0].size2())(Zs[0][:nx, :], Zs[0][nx:, :], pm) if nL else ca.MX(1, N * n_f)
        Jm = ca.densify(J_fn(wm, Pm, Lvals))
        gm, jac_m = jac_fn(wm, Pm, *[a for a, _ in jacs], *[b for _, b in jacs])
        Hm = hess_fn(wm, Pm, lfm, lgm, *hvals, *hblocks, *vblocks)
        self._w, self._P = wm, Pm
        self._nlp = {"x": wm, "p": Pm, "f": Jm, "g": Gm[1:]}
        self._deriv_opts = {
            "jac_g": ca.Function("nlp_jac_g", [wm, Pm], [gm, jac_m], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [wm, Pm, lfm, lgm], [Hm], ["x", "p", "lam_f", "lam_g"],
                                    ["hess_gamma_x_x"]),
        }
        self._J = ca.Function("J", [wm, Pm], [Jm * Pm[npar]])  # unscaled, as the legacy path
        self._f_map = self._f.map(N)

    # ---- numeric bounds ----------------------------------------------------------------
    def _bounds(self):
        ocp, N, m, sl = self.ocp, self.N, self.sch.n_colloc, self.slices
        lbx, ubx = np.zeros(self.nw), np.zeros(self.nw)
        xl, xu = ocp.x_lb / self.sx, ocp.x_ub / self.sx
        x0l = np.maximum(ocp.x0_lb, ocp.x_lb) / self.sx
        x0u = np.minimum(ocp.x0_ub, ocp.x_ub) / self.sx
        if np.any(x0l > x0u):
            raise ValueError("initial-state box is empty (x0 bounds outside the state bounds)")
        xml, xmu = np.tile(xl, N + 1), np.tile(xu, N + 1)
        xml[: self.nx], xmu[: self.nx] = x0l, x0u
        lbx[sl["xm"]], ubx[sl["xm"]] = xml, xmu
        lbx[sl["xc"]], ubx[sl["xc"]] = np.tile(xl, m * N), np.tile(xu, m * N)
        lbx[sl["u"]] = np.tile(ocp.u_lb / self.su, self.n_un * N)
        ubx[sl["u"]] = np.tile(ocp.u_ub / self.su, self.n_un * N)
        tl, tu = ocp.tf_bounds()
        lbx[sl["tf"]], ubx[sl["tf"]] = tl / self.st, tu / self.st
        lbg, ubg = [], []
        for kind, n in self.g_kinds:
            if kind in ("defect", "continuity", "control_continuity"):
                lbg.append(np.zeros(n))
                ubg.append(np.zeros(n))
            elif kind in ("path", "path_mesh"):
                reps = n // self.nh
                lo = np.concatenate([lb / s for lb, _, s in self._path_bounds])
                hi = np.concatenate([ub / s for _, ub, s in self._path_bounds])
                lbg.append(np.tile(lo, reps))
                ubg.append(np.tile(hi, reps))
            else:
                lbg.append(np.concatenate([lb / s for lb, _, s in self._term_bounds]))
                ubg.append(np.concatenate([ub / s for _, ub, s in self._term_bounds]))
        self.lbx, self.ubx = lbx, ubx
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)

    def _solver(self, warm: bool) -> ca.Function:
        """IPOPT solver (cold, or warm-start settings), created lazily and cached."""
        if warm not in self._solvers:
            opts = self.method.ipopt_dict(warm)
            opts.update(self._deriv_opts)
            if opts.get("ipopt.hessian_approximation") != "exact":
                opts.pop("hess_lag", None)
            if self._callback is not None:
                opts["iteration_callback"] = self._callback
            self._solvers[warm] = ca.nlpsol("collocation_nlp", "ipopt", self._nlp, opts)
        return self._solvers[warm]

    # ---- times of all nodes ------------------------------------------------------------
    def node_times(self, tf: float):
        """Mesh times (N+1,), collocation times (N, m), control times (N,) or (N, n_un), in s."""
        c, mesh = self.cmesh, self.mesh
        t_mesh = tf * c
        t_col = tf * (c[:-1, None] + mesh[:, None] * self.sch.tau[None, :])
        if self.continuous:
            t_u = tf * (c[:-1, None] + mesh[:, None] * self.sch.unodes[None, :])
        else:
            t_u = t_mesh[:-1]
        return t_mesh, t_col, t_u

    # ---- initial guess -------------------------------------------------------------------
    def _default_controls(self, n):
        u0 = np.clip(np.zeros(self.nu), self.ocp.u_lb, self.ocp.u_ub)
        return np.tile(u0, (n, 1))

    def initial_guess(self, guess=None) -> np.ndarray:
        """Scaled decision vector from ``None``, a :class:`TrajectoryGuess` or a :class:`Solution`."""
        ocp = self.ocp
        if isinstance(guess, Solution):
            if guess.nx != self.nx or guess.nu != self.nu:
                raise ValueError("warm-start Solution has different state/control sizes")
            tf = guess.tf
            x_of = guess.state_at
            u_of = guess.control_at
        else:
            if guess is None:
                finite0 = np.isfinite(ocp.x0_lb) & np.isfinite(ocp.x0_ub)
                mid = np.zeros(self.nx)
                mid[finite0] = 0.5 * (ocp.x0_lb[finite0] + ocp.x0_ub[finite0])
                guess = TrajectoryGuess([0.0, 1.0], np.vstack([mid, mid]), None, ocp.tf_initial())
            ts = np.asarray(guess.t, float)
            tf = float(guess.tf if guess.tf is not None else ts[-1])
            span = ts[-1] - ts[0] if ts[-1] > ts[0] else 1.0
            xs = np.asarray(guess.x, float).reshape(ts.size, self.nx)

            def x_of(t, ts=ts, xs=xs, span=span, tf=tf):
                return interp_columns(ts[0] + np.asarray(t) / tf * span, ts, xs)

            if guess.u is None:
                def u_of(t):
                    return self._default_controls(np.size(t))
            else:
                us = np.asarray(guess.u, float).reshape(ts.size, self.nu)

                def u_of(t, ts=ts, us=us, span=span, tf=tf):
                    return interp_columns(ts[0] + np.asarray(t) / tf * span, ts, us)

        tl, tu = ocp.tf_bounds()
        tf = float(np.clip(tf, tl, tu)) if ocp.free_time else tl
        t_mesh, t_col, t_u = self.node_times(tf)
        if not self.continuous:  # sample each interval's control at its midpoint
            t_u = 0.5 * (t_mesh[:-1] + t_mesh[1:])
        clipx = lambda v: np.clip(v, ocp.x_lb, ocp.x_ub)  # noqa: E731
        w0 = np.zeros(self.nw)
        xm = clipx(np.atleast_2d(x_of(t_mesh)))
        xm[0] = np.clip(xm[0], np.maximum(ocp.x0_lb, ocp.x_lb), np.minimum(ocp.x0_ub, ocp.x_ub))
        w0[self.slices["xm"]] = (xm / self.sx).ravel()
        xc = clipx(np.atleast_2d(x_of(t_col.ravel())))
        w0[self.slices["xc"]] = (xc / self.sx).ravel()
        if self.nu:
            uu = np.clip(np.atleast_2d(u_of(t_u.ravel())), ocp.u_lb, ocp.u_ub)
            w0[self.slices["u"]] = (uu / self.su).ravel()
        w0[self.slices["tf"]] = tf / self.st
        return w0

    # ---- solve -------------------------------------------------------------------------
    def solve(self, guess=None, params=None, x0=None, warm_start: str = "auto") -> Solution:
        """Solve the NLP.

        Parameters
        ----------
        guess : None, TrajectoryGuess or Solution
            Initial guess. A Solution is interpolated with its collocation polynomials
            (works across meshes and schemes); on the identical NLP its multipliers are
            reused too (primal-dual warm start).
        params : array_like, optional
            Parameter values overriding ``ocp.params`` (no rebuild needed).
        x0 : array_like, optional
            Fixed initial state overriding the problem's initial box.
        warm_start : {'auto', 'primal', 'full'}
            ``'auto'``: full when the guess is a Solution of an identical NLP, else primal.

        Returns
        -------
        Solution
        """
        pvals = self.ocp.params if params is None else _vec(params, self.npar, 0.0)
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        if x0 is not None:
            x0s = _vec(x0, self.nx, 0.0) / self.sx
            lbx[: self.nx], ubx[: self.nx] = x0s, x0s
        w0 = np.clip(self.initial_guess(guess), lbx, ubx)
        if isinstance(guess, Solution) and guess.obj_scale and warm_start != "primal":
            obj_scale = guess.obj_scale
        elif self.obj_scale_user is not None:
            obj_scale = float(self.obj_scale_user)
        else:
            obj_scale = self._auto_objective_scale(w0, pvals)
        full = (isinstance(guess, Solution) and warm_start in ("auto", "full") and guess.lam_x is not None
                and guess.signature == self.signature(obj_scale))
        if warm_start == "full" and not full:
            raise ValueError("full warm start needs a Solution of the identical NLP")
        args = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, p=np.append(pvals, obj_scale))
        if full:
            args.update(lam_x0=guess.lam_x, lam_g0=guess.lam_g)
        solver = self._solver(warm=full)
        self._obj_ref[0] = obj_scale
        if self._callback is not None:
            self._callback.iteration = 0
        res = solver(**args)
        return self._make_solution(res, solver.stats(), pvals, obj_scale)

    def _auto_objective_scale(self, w0, pvals) -> float:
        """|J| at the initial guess, clipped to [1e-2, 1e6] (1 when the guess gives ~0)."""
        J0 = abs(float(self._J(w0, np.append(pvals, 1.0))))
        return float(np.clip(J0, 1e-2, 1e6)) if np.isfinite(J0) and J0 > 1e-6 else 1.0

    def _make_solution(self, res, stats, pvals, obj_scale) -> Solution:
        N, nx, nu, m, sl = self.N, self.nx, self.nu, self.sch.n_colloc, self.slices
        w = np.asarray(res["x"]).ravel()
        tf = float(w[sl["tf"]][0] * self.st)
        x_mesh = w[sl["xm"]].reshape(N + 1, nx) * self.sx
        x_col = w[sl["xc"]].reshape(N, m, nx) * self.sx
        uflat = w[sl["u"]].reshape(-1, nu) * self.su if nu else np.zeros((N * self.n_un, 0))
        u = uflat.reshape(N, self.n_un, nu) if self.continuous else uflat.reshape(N, nu)
        t_mesh, t_col, t_u = self.node_times(tf)
        # xdot at both ends of each interval with that interval's control (HS interpolation)
        if self.continuous:
            u_s = np.einsum("r,kri->ki", self.sch.control_weights([0.0])[0], u)
            u_e = np.einsum("r,kri->ki", self.sch.control_weights([1.0])[0], u)
        else:
            u_s = u_e = u
        f0 = np.asarray(self._f_map(x_mesh[:-1].T, u_s.T, pvals)).T
        f1 = np.asarray(self._f_map(x_mesh[1:].T, u_e.T, pvals)).T
        time_fn = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
        return Solution(
            status=str(stats.get("return_status", "unknown")),
            success=bool(stats.get("success", False)),
            objective=float(res["f"]) * obj_scale,
            tf=tf,
            iterations=int(stats.get("iter_count", -1)),
            solve_time=float(stats.get("t_wall_total", np.nan)),
            function_time=float(time_fn),
            scheme=self.sch.name,
            degree=self.sch.degree,
            mesh=self.mesh.copy(),
            controls=self.method.controls,
            t_mesh=t_mesh,
            x_mesh=x_mesh,
            t_colloc=t_col,
            x_colloc=x_col,
            u=u,
            t_u=t_u,
            xdot_ends=np.stack([f0, f1], axis=1),
            lam_x=np.asarray(res["lam_x"]).ravel(),
            lam_g=np.asarray(res["lam_g"]).ravel(),
            obj_scale=obj_scale,
            signature=self.signature(obj_scale),
            build_time=self.build_time,
            state_names=list(self.ocp.state_names),
            control_names=list(self.ocp.control_names),
        )
