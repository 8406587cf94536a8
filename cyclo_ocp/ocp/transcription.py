"""Direct collocation transcription of an :class:`~cyclo_ocp.ocp.problem.OCP` (the method says HOW).

Construction
------------
One construction (:meth:`CollocationNLP._build_outer`): the model functions (dynamics,
Lagrange integrand, path constraints) enter only through mapped per-point SX functions
``phi(z, p_fixed)`` of ``z = [t, tf, x, u, p_free]``, a constant linear map of the
decision vector; everything else (defects, continuity, quadrature, boundary constraints,
Mayer term, rate penalty) is one SX "outer" function of the decision vector and the point
values, linear in the latter. Two ways to differentiate it:

* ``derivatives='structured'`` (default, :meth:`CollocationNLP._build_structured`): the NLP
  Jacobian and the Lagrangian Hessian are assembled by the chain rule from per-point
  Jacobians/Hessians (passed to IPOPT as ``jac_g`` / ``hess_lag``), so derivative cost is
  (points x one point) and the build does not expand the NLP. Measured on explorer_cp
  heave, N = 30: build 36 s -> 2 s, 219 -> 102 ms per iteration (VM); ``jit=True``
  compiles the point functions with gcc (cached on disk).
* ``derivatives='casadi'``: the same functions composed in an MX graph and differentiated
  by CasADi (``expand=True`` turns it into one SX NLP: slower build, faster evaluations).

Time is ``t = tf * tau`` with tf a (possibly fixed) decision variable; interval k spans
``tf * [c_k, c_k + m_k]`` with mesh fractions m_k summing to 1. Every point function gets
its own t (and tf), so time-varying problems need no clock state.

Controls
--------
``controls='constant'`` (default): one value per interval; forward re-simulation must hold
it (zero-order hold) over the interval, right-continuous at mesh points. Simple and
robust for bang-bang optima, but it limits the accuracy of smooth problems to about
second order in h (see ``docs/ocp_library.md``).
``controls='continuous'``: within an interval u(tau) is a polynomial of degree d
(``control_degree``, default: one less than the number of points where f is evaluated,
i.e. K - 1 for Radau/Gauss, 2 for Hermite-Simpson) in Bernstein form, and the interval
polynomials join continuously at mesh points. The Bernstein coefficients are the decision
variables and are bounded by the control bounds, so the control respects its bounds at
every time, not only at the nodes (convex-hull property); without active bounds this is
the same space of controls as the interpolating polynomial through the nodes. Re-simulate
with :meth:`Solution.control_at` (or :func:`cyclo_ocp.ocp.refine.simulate_solution`),
which evaluates exactly that polynomial, so the re-simulated plant gets exactly the
controls of the optimum.

Path constraints
----------------
Imposed where the control that is flown acts: at the collocation points, and with
piecewise-constant controls also at each interval's left end (the held value acts from
there). A constraint affine in (x, u) with constant coefficients (``u1 + u2 <= 1``,
``u + x1/6 <= 0``, a corridor) is, on each interval, a polynomial of tau (Radau/Gauss
states are polynomials of degree K): it is imposed on that polynomial's Bernstein
coefficients instead (the control's own ones when it is affine in u alone and the controls
are continuous), so it holds at every time by the convex-hull property, on the collocation
polynomials the solution reports. Every other path constraint holds at those points only;
:func:`cyclo_ocp.ocp.path_check.path_violations` measures it between them after the solve
(``Solution.path_violation_max``).
"""

from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass, replace
from typing import Callable

import casadi as ca
import numpy as np

from .. import runtime
from .collocation import ControlBasis, bernstein_basis, make_scheme, normalize_mesh, uniform_mesh
from .jit import OCP_JIT_FLAGS, jit_enabled, jit_flags, jit_many, upgrade_flags, with_vm_derivatives
from .problem import OCP, _box_scale, _vec
from .solution import Solution, TrajectoryGuess, interp_columns
from .dual_transfer import transfer_multipliers
from .path_check import path_violations
from .stage_order import StageOrder, check_problem, fatrop_options

CONTROL_MODES = ("constant", "continuous")
ACCEPTABLE = "Solved_To_Acceptable_Level"  # IPOPT: only the looser acceptable_* tolerances met
AUTO_COARSE_INTERVALS = 10
DERIVATIVE_MODES = ("structured", "casadi")
SOLVERS = ("ipopt", "fatrop")
TF_LAYOUTS = ("single", "stage")
STATE_BOUNDS = ("all", "mesh")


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
        self.iteration += 1
        if runtime.should_stop():  # a signal or --max-time: 1 asks IPOPT to stop (User_Requested_Stop)
            return [1]
        runtime.progress(f"IPOPT iteration {self.iteration - 1}")
        if self._fn is not None:
            g = np.asarray(arg[2]).ravel()
            lbg, ubg = self._bounds[0]
            viol = float(np.max(np.concatenate([[0.0], lbg - g, g - ubg]))) if g.size else 0.0
            self._fn(self.iteration - 1, float(arg[1]) * self._obj[0], viol)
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
        ``'constant'`` (piecewise constant, default) or ``'continuous'`` (Bernstein
        polynomials joined continuously, bounded everywhere; see the module docstring).
    control_degree : int, optional
        Degree d of the continuous control polynomial (1 = piecewise linear), between 1
        and (number of f evaluation points per interval) - 1; default the largest.
    expand : bool
        Only for ``derivatives='casadi'``: expand the NLP to SX before solving (slower
        build, faster iterations). The structured derivatives are SX already.
    derivatives : str
        ``'structured'`` (default): first and second derivatives are assembled from
        per-point SX Jacobians/Hessians of the model functions (see the module docstring);
        ``'casadi'``: CasADi's automatic derivatives of the whole NLP (the former method).
    jit : bool or 'auto'
        Compile the per-point model functions and their derivatives to C with the system
        compiler (``cc``/``gcc``), cached on disk by a hash of the generated code
        (:data:`cyclo_ocp.ocp.jit.JIT_CACHE`); falls back to the CasADi VM when
        compilation fails. ``'auto'`` (default): compile when a C compiler exists (and
        ``CYCLO_OCP_JIT`` is not ``0``). The build time is ``Solution.jit_compile_time``
        (part of ``build_time``; near zero once cached).
    jit_flags : tuple of str, optional
        Compiler flags (default :data:`cyclo_ocp.ocp.jit.OCP_JIT_FLAGS`, ``-O0``: builds
        in seconds, and a detached background job builds the ``-O1`` libraries that every
        later build of the same functions then prefers, see :mod:`cyclo_ocp.ocp.jit`;
        ``('-O1',)`` evaluates faster after a longer first build, with no upgrade job).
    coarse_intervals : int, 'auto' or None
        Solve first on this many uniform intervals and start from that optimum
        (interpolated by its collocation polynomials) when the guess is not a
        :class:`Solution` and the mesh is finer. ``'auto'`` (default): 10 intervals
        when the mesh has at least 20 and the guess gives no control values (no guess,
        or a :class:`TrajectoryGuess` without ``u``): the default control guess (0 clipped
        to the bounds) can sit on a degenerate point, e.g. a thrust angle entering through
        sin/cos (COPS particle steering from u = 0: 55 iterations and 39 s at N = 100,
        over 300 s at N = 200; from the coarse start 8 iterations, 1.5 / 2.9 s,
        docs/ocp_library.md). ``None``: off. The coarse NLP is built once and reused;
        its iterations and time are reported in ``Solution.coarse_iterations`` and
        ``coarse_solve_time`` (and included in ``solve_time``). A failed coarse solve
        falls back to the original guess. Measured on the shipped U-turn and heave at
        N = 50 (``docs/speed.md``): 4-13x fewer fine-mesh iterations.
    coarse_tol : float, optional
        IPOPT ``tol`` of the coarse solve (default: ``tol``). The coarse optimum is only a
        start: ``1e-3`` measured 0.73 -> 0.48 s on the fin heave and 1.78 -> 1.51 s on the CP
        U-turn at N = 50 (docs/speed.md), but it can move a non-convex problem to another
        local optimum, so it is not the default.
    coarse_ipopt_options : dict, optional
        IPOPT options of the coarse solve only, over ``ipopt_options``. The CP heave's
        coarse start (adaptive barrier) crawls through 127 iterations under heavy
        Hessian regularisation; ``{"mu_strategy": "monotone", "mu_init": 0.01}`` takes 46
        (with ``coarse_tol=1e-4``), but on the CP U-turn it leads to another, 0.14 % slower
        local optimum (docs/speed.md): not the default.
    coarse_duals : bool
        Start the fine solve from the coarse optimum's multipliers as well, moved to the
        fine mesh by :func:`cyclo_ocp.ocp.dual_transfer.transfer_multipliers`, with IPOPT's
        warm-start settings, a monotone barrier from ``coarse_warm_mu`` and bound pushes
        ``coarse_warm_push``. CP U-turn at N = 50: 34 instead of 56 fine iterations. The
        fine optimum moves within ~3e-5 relative (these NLPs have many nearby local
        optima), so it is not the default.
    coarse_warm_mu : float
        IPOPT ``mu_init`` of the fine solve warm-started by ``coarse_duals``.
    coarse_warm_push : float
        IPOPT ``warm_start_*_push`` / ``_frac`` of that solve.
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
        ``progress(iteration, objective, max_violation)`` called every IPOPT iteration
        (not called by fatrop).
    solver : str
        ``'ipopt'`` (default) or ``'fatrop'``: the NLP in stage order with one final-time
        copy per mesh point, solved by fatrop's Riccati-based interior-point method
        (:mod:`cyclo_ocp.ocp.stage_order`; needs ``derivatives='casadi'``, piecewise-constant
        controls, no free parameters, no control-rate penalty and a scheme whose interval
        ends are collocation points). ``ipopt_options`` do not apply to it. Measured
        slower than IPOPT with the structured derivatives on the shipped problems
        (``docs/speed.md``).
    tf_layout : str
        ``'single'`` (default): one final-time variable, which every interval's length
        multiplies, so the KKT matrix has a dense tf row and column. ``'stage'``: one copy
        tf_k per mesh point with tf_k = tf_k+1 (fatrop's layout, used with IPOPT too): the
        KKT matrix is banded. Free final time only (a fixed tf keeps one variable).
        Measured on the CP heave (docs/speed.md): MUMPS and IPOPT's own work per iteration
        about the same at N = 50, 39 % less at N = 100; another iterate path, so another
        of the nearby local optima. Not the default.
    state_bounds : str
        ``'all'`` (default): the state bounds hold at every mesh and collocation point.
        ``'mesh'``: at the mesh points only (rockit's NLP), the collocation states are
        free, so between mesh points the collocation polynomial may leave the bounds.
        The fin heave's pitch runs along its -30 deg bound, and bounding every
        collocation state keeps IPOPT's barrier busy there (docs/speed.md). Not the default.
    solver_options : dict, optional
        Extra fatrop options (e.g. ``{"mu_init": 0.1}``).
    accept_acceptable : bool
        Count IPOPT's ``Solved_To_Acceptable_Level`` (its looser ``acceptable_*``
        tolerances met for a few iterations, not ``tol``) as a success. Default False:
        such a solve keeps that status and ``success=False``.
    check_points_per_interval : int
        Points per interval (both ends included) where the path constraints are checked
        after the solve, between the nodes, on the collocation polynomials with the
        control that is flown (``Solution.path_violation_max``).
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
    jit: bool | str = "auto"
    jit_flags: tuple | None = None
    coarse_intervals: int | str | None = "auto"
    coarse_tol: float | None = None
    coarse_ipopt_options: dict | None = None
    coarse_duals: bool = False
    coarse_warm_mu: float = 1e-5
    coarse_warm_push: float = 1e-8
    threads: int = 1
    control_degree: int | None = None
    solver: str = "ipopt"
    tf_layout: str = "single"
    state_bounds: str = "all"
    solver_options: dict | None = None
    accept_acceptable: bool = False
    check_points_per_interval: int = 10

    def __post_init__(self):
        if self.derivatives not in DERIVATIVE_MODES:
            raise ValueError(f"derivatives must be one of {DERIVATIVE_MODES}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {SOLVERS}, not {self.solver!r}")
        if self.tf_layout not in TF_LAYOUTS:
            raise ValueError(f"tf_layout must be one of {TF_LAYOUTS}, not {self.tf_layout!r}")
        if self.state_bounds not in STATE_BOUNDS:
            raise ValueError(f"state_bounds must be one of {STATE_BOUNDS}, not {self.state_bounds!r}")
        if self.solver == "fatrop" and self.derivatives != "casadi":
            # CasADi's fatrop interface takes no user Jacobian/Hessian functions: it
            # differentiates the NLP itself, so the structured assembly cannot reach it
            raise ValueError("solver 'fatrop' needs derivatives='casadi'")
        self.collocation = make_scheme(self.scheme, self.degree)
        self.scheme, self.degree = self.collocation.name, self.collocation.degree
        self.mesh = uniform_mesh(self.intervals) if self.mesh is None else normalize_mesh(self.mesh)
        self.intervals = int(self.mesh.size)
        if self.controls not in CONTROL_MODES:
            raise ValueError(f"controls must be one of {CONTROL_MODES}")
        if self.controls == "continuous":
            top = self.collocation.unodes.size - 1
            d = top if self.control_degree is None else int(self.control_degree)
            if top < 1 and self.control_degree is None:
                # a degree-0 control polynomial joined continuously would be one global constant
                raise ValueError("continuous controls need at least 2 control nodes (degree >= 2)")
            if not 1 <= d <= max(top, 1):
                raise ValueError(f"control_degree must be between 1 and {max(top, 1)} for {self.scheme} "
                                 f"degree {self.degree}; got {self.control_degree}")
            self.control_basis = ControlBasis("bernstein", d)
        else:
            if self.control_degree not in (None, 0):
                raise ValueError("control_degree applies to controls='continuous' only")
            self.control_basis = ControlBasis("constant", 0)

    def with_mesh(self, mesh) -> "DirectCollocation":
        """Same method on another mesh (e.g. from :func:`cyclo_ocp.ocp.refine.refine_mesh`)."""
        return replace(self, mesh=np.asarray(mesh, float), intervals=len(mesh))

    def transcribe(self, ocp: OCP) -> "CollocationNLP":
        """Build the NLP (and IPOPT solver) for ``ocp``."""
        return CollocationNLP(ocp, self)

    def solve(self, ocp: OCP, guess=None, **kwargs) -> Solution:
        """Transcribe and solve in one call; see :meth:`CollocationNLP.solve`."""
        return self.transcribe(ocp).solve(guess, **kwargs)

    def ipopt_dict(self, warm: bool | str = False) -> dict:
        """nlpsol options: exact Hessian, MUMPS, tolerance, verbosity, timing."""
        opts = {
            "hessian_approximation": "exact",
            "linear_solver": "mumps",
            "tol": self.tol,
            "max_iter": self.max_iter,
            "print_level": 0 if self.quiet else 5,
            "sb": "yes",
        }
        if warm == "coarse":
            # Start from the coarse-mesh optimum with its multipliers moved to this mesh
            # (cyclo_ocp.ocp.dual_transfer): close to, not on, this NLP's central path, so
            # a moderate barrier parameter and bound pushes (see coarse_duals).
            push = self.coarse_warm_push
            opts.update(warm_start_init_point="yes", warm_start_bound_push=push,
                        warm_start_bound_frac=push, warm_start_slack_bound_push=push,
                        warm_start_slack_bound_frac=push, warm_start_mult_bound_push=push)
        elif warm:
            # Restart from a converged primal-dual point: keep the iterate inside the
            # bounds almost unchanged and start with a small barrier parameter.
            opts.update(warm_start_init_point="yes", warm_start_bound_push=1e-9,
                        warm_start_bound_frac=1e-9, warm_start_slack_bound_push=1e-9,
                        warm_start_slack_bound_frac=1e-9, warm_start_mult_bound_push=1e-9,
                        mu_init=1e-7)
        opts.update(self.ipopt_options or {})
        if warm == "coarse":
            # the adaptive barrier oracle re-raises mu from a warm start: 151 instead of 34
            # fine iterations on the CP U-turn at N = 50 (docs/speed.md)
            opts.update(mu_strategy="monotone", mu_init=self.coarse_warm_mu)
        out = {"ipopt." + k: v for k, v in opts.items()}
        out.update(print_time=not self.quiet, record_time=True,
                   expand=self.expand and self.derivatives == "casadi")
        return out


# =========================================================================== the NLP
class CollocationNLP:
    """A transcribed OCP: decision-vector layout, bounds, and IPOPT solvers.

    Decision variables are stored scaled (``x / s_x``, ``u / s_u``, ``tf / s_t``,
    ``p / s_p``) in the order [mesh states (nx, N+1) | collocation states (nx, m N) |
    control coefficients (nu, n_c N) | tf | free parameters]; defects are divided by the
    state scale, path/boundary constraints by their own scale, the objective by
    ``obj_scale`` (an NLP parameter, chosen per solve). Fixed parameters are NLP
    parameters (changed per solve without a rebuild).
    """

    def __init__(self, ocp: OCP, method: DirectCollocation):
        t0 = time.perf_counter()
        self.ocp, self.method, self.sch = ocp, method, method.collocation
        self.mesh = method.mesh
        self.N, self.nx, self.nu, self.npar = method.intervals, ocp.nx, ocp.nu, ocp.n_params
        self.continuous = method.controls == "continuous"
        self.cb = method.control_basis
        self.nc = self.n_un = self.cb.n_coef
        sc = ocp.resolved_scaling()
        self.sx, self.su, self.st, self.obj_scale_user = sc.x, sc.u, sc.t, sc.objective
        self.ifree, self.ifix = ocp.free_params, ocp.fixed_params
        self.nfree, self.nfix = self.ifree.size, self.ifix.size
        self.sp = sc.p[self.ifree]
        self._f = ocp.dynamics_fn()
        self._L = ocp.lagrange_fn()
        self._M = ocp.mayer_fn()
        self._all_paths = ocp.path_fns()
        self._all_path_bounds = [self._constraint_bounds(c, h.numel_out(0), "path")
                                 for c, h in zip(ocp.path, self._all_paths)]
        # A constraint affine in (x, u) with constant coefficients is, on each interval, a
        # polynomial in tau: it holds at every time when its Bernstein coefficients do
        # (convex hull), so it is imposed on them instead of at the nodes. Affine in u
        # alone (continuous controls): the control's own coefficients (degree d); with the
        # state (Radau/Gauss, whose states are polynomials of degree K): the degree-K
        # coefficients of the state polynomial and of the (degree-elevated) control. Every
        # other path constraint is imposed at the nodes and checked between them after
        # the solve (Solution.path_violation_max).
        on_coef = [self._hull_kind(h) for h in self._all_paths]
        self._paths = [h for h, c in zip(self._all_paths, on_coef) if c is None]
        self._path_bounds = [b for b, c in zip(self._all_path_bounds, on_coef) if c is None]
        self._coef_paths = [(_affine_coefficients(h), b, c) for h, b, c in
                            zip(self._all_paths, self._all_path_bounds, on_coef) if c is not None]
        self._coef_cols = {"u": self.nc, "xu": self.sch.nodes.size}
        self.nh_coef = sum(b[0].size * self._coef_cols[c] for _, b, c in self._coef_paths)
        self._terms = ocp.boundary_fns()
        self._term_bounds = [self._constraint_bounds(c, g.numel_out(0), "boundary")
                             for c, g in zip(ocp.terminal, self._terms)]
        self.nh = sum(h.numel_out(0) for h in self._paths)
        # one tf copy per mesh point (tf_k = tf_k+1): the stage structure fatrop needs, and a
        # banded KKT matrix for IPOPT (no dense tf row and column)
        self.fatrop = method.solver == "fatrop"
        self.stage_tf = self.fatrop or (method.tf_layout == "stage" and ocp.free_time)
        if self.fatrop:
            check_problem(self)
        self._layout()
        # compiled point functions (derivatives='structured'): resolved 'auto', build figures
        self.jit = method.derivatives == "structured" and jit_enabled(method.jit)
        self.jit_stats = {"compile_s": 0.0, "built": 0, "cached": 0}
        self._build_outer()
        if method.derivatives == "structured":
            self._build_structured()
        else:
            self._build_casadi()
            self._deriv_opts = {}
        self._bounds()
        self._solvers = {}
        self._bounds_ref, self._obj_ref = [(self.lbg, self.ubg)], [1.0]
        self._callback = None
        if method.solver != "fatrop":  # always: it also stops IPOPT on a signal or --max-time
            self._callback = _IterationCallback(self.nw, self.ng, self.nfix + 1, method.progress,
                                                self._obj_ref, self._bounds_ref)
        self._solver(warm=False)
        self.build_time = time.perf_counter() - t0

    # ---- layout --------------------------------------------------------------------
    def _layout(self):
        N, nx, nu, m = self.N, self.nx, self.nu, self.sch.n_colloc
        sizes = [("xm", nx * (N + 1)), ("xc", nx * m * N), ("u", nu * self.nc * N),
                 ("tf", N + 1 if self.stage_tf else 1), ("p", self.nfree)]
        self.slices, i = {}, 0
        for name, n in sizes:
            self.slices[name] = slice(i, i + n)
            i += n
        self.nw = i
        c = np.concatenate([[0.0], np.cumsum(self.mesh)])
        c[-1] = 1.0
        self.cmesh = c  # normalised mesh times in [0, 1]
        if self.continuous or not self.sch.end_is_node:
            self.mesh_path_points = np.array([0]) if self.sch.end_is_node else np.arange(N + 1)
        else:
            # a piecewise-constant control already acts at its interval's left end (it is
            # held right-continuously): impose the path constraints there with that value
            self.mesh_path_points = np.arange(N)
        self.nz = 2 + nx + nu + self.nfree  # point inputs z = [t, tf, x, u, free p]

    def _constraint_bounds(self, con, n, kind):
        what = f"{kind} constraint {con.name!r}"
        lb, ub = _vec(con.lb, n, 0.0, f"{what} returns {n} value(s) but lb"), \
            _vec(con.ub, n, 0.0, f"{what} returns {n} value(s) but ub")
        if np.any(lb > ub):
            raise ValueError(f"{what}: lb > ub")
        scale = _box_scale(lb, ub) if con.scale is None else _vec(con.scale, n, 1.0, f"{what} scale")
        return lb, ub, scale

    def signature(self, obj_scale: float) -> str:
        """Hash of everything the multipliers depend on (layout and scaling)."""
        key = repr((self.sch.name, self.sch.degree, self.method.controls, self.cb.kind, self.cb.degree, self.nx,
                    self.nu, self.nfree, self.nw, self.ng, np.round(self.mesh, 14).tolist(), self.sx.tolist(),
                    self.su.tolist(), self.sp.tolist(), self.st, obj_scale)
                   + ((("state_bounds", "mesh"),) if self.method.state_bounds == "mesh" else ()))
        return hashlib.sha1(key.encode()).hexdigest()[:16]

    # ---- symbolic construction: point sets and the outer function -------------------
    def _full_params(self, pfix, pfree):
        """The parameter vector p (fixed entries from the NLP parameters, free from w)."""
        parts = [None] * self.npar
        for j, i in enumerate(self.ifix):
            parts[i] = pfix[j]
        for j, i in enumerate(self.ifree):
            parts[i] = pfree[j]
        return ca.vertcat(*parts) if parts else ca.SX(0, 1)

    def _point_function(self, name, fns) -> ca.Function:
        """phi(z, p_fixed) = [fn(t, x, u, p, tf) for fn in fns] with z = [t, tf, x, u, free p]."""
        nx, nu = self.nx, self.nu
        zs, pf = ca.SX.sym("z", self.nz), ca.SX.sym("pfix", self.nfix)
        t, tf, x, u, pv = zs[0], zs[1], zs[2:2 + nx], zs[2 + nx:2 + nx + nu], zs[2 + nx + nu:]
        p = self._full_params(pf, pv)
        out = [fn(t, x, u, p, tf) for fn in fns]
        return ca.Function(name, [zs, pf], [ca.vertcat(*out) if out else ca.SX(0, 1)], ["z", "pfix"], ["phi"])

    def _build_outer(self):
        """The NLP as ``G(w, P, Phi...) = [J / obj_scale; g]``, linear in the point values Phi.

        The model functions enter only through "point sets": each point evaluates
        ``phi(z, p_fixed)`` (dynamics, Lagrange integrand, path constraints) at inputs
        ``z = [t, tf, x, u, p_free]`` that are a constant linear map ``S`` of the decision
        vector (t = tf * tau is linear in the tf variable). Both derivative modes use this
        one construction of the defects, quadrature, constraints, rate penalty and cost.
        """
        N, nx, nu, m, sl, sch, cb = self.N, self.nx, self.nu, self.sch.n_colloc, self.slices, self.sch, self.cb
        nc, n_f, nfix = self.nc, sch.unodes.size, self.nfix
        sx, su = ca.DM(self.sx), ca.DM(self.su)
        w = ca.SX.sym("w", self.nw)
        P = ca.SX.sym("P", nfix + 1)  # [fixed params, objective scale]
        pfix, obj_scale = P[:nfix], P[nfix]
        pfree = w[sl["p"]] * ca.DM(self.sp)
        p = self._full_params(pfix, pfree)
        Xm = ca.reshape(w[sl["xm"]], nx, N + 1)
        Xc = ca.reshape(w[sl["xc"]], nx, m * N)
        Cs = ca.reshape(w[sl["u"]], nu, nc * N)
        tfs = w[sl["tf"]] * self.st
        tf = tfs[-1]  # the boundary terms' tf (the last copy when there is one per mesh point)
        tf_k = [tfs[k] if self.stage_tf else tf for k in range(N + 1)]  # interval k's own tf
        Xk = [ca.horzcat(Xm[:, k], Xc[:, k * m:(k + 1) * m]) * ca.repmat(sx, 1, m + 1) for k in range(N)]
        Csk = [Cs[:, k * nc:(k + 1) * nc] for k in range(N)]
        Ck = [c_ * ca.repmat(su, 1, nc) for c_ in Csk]  # physical coefficients
        Bf = ca.DM(cb.values(sch.unodes).T)  # (nc, n_f): control at the f nodes
        b0, b1 = ca.DM(cb.values([0.0]).T), ca.DM(cb.values([1.0]).T)
        fidx = sch.f_index.tolist()

        def zcols(tau_row, X, U, tf_row):
            n = X.size2()
            return ca.vertcat(tf_row * tau_row, tf_row, X, U, ca.repmat(pfree, 1, n))

        c = self.cmesh
        n_f0 = sch.unodes.size
        Zf = ca.horzcat(*[zcols(ca.DM(c[k] + self.mesh[k] * sch.unodes).T, Xk[k][:, fidx], Ck[k] @ Bf,
                                ca.repmat(tf_k[k], 1, n_f0)) for k in range(N)])
        nL = 1 if self._L is not None else 0
        sets = [("colloc", self._point_function("phi_colloc", [self._f] + ([self._L] if nL else []) + self._paths),
                 Zf)]
        nh, pts = self.nh, self.mesh_path_points
        if nh:
            u_all = ca.horzcat(*[c_ @ b0 for c_ in Ck], Ck[-1] @ b1)
            Zm = zcols(ca.DM(c[pts]).T, Xm[:, pts.tolist()] * ca.repmat(sx, 1, pts.size), u_all[:, pts.tolist()],
                       ca.horzcat(*[tf_k[int(j)] for j in pts]))
            sets.append(("mesh", self._point_function("phi_mesh", self._paths), Zm))
        Phis = [ca.SX.sym(f"Phi_{name}", fn.numel_out(0), Z.size2()) for name, fn, Z in sets]
        Smats = [ca.evalf(ca.jacobian(ca.vec(Z), w)) for _, _, Z in sets]
        path_scale = ca.DM(np.concatenate([s for _, _, s in self._path_bounds])) if nh else ca.DM(0, 1)

        A, Wf = ca.DM(sch.A), ca.DM(sch.W[sch.f_index])
        end, quadw = ca.DM(sch.end), ca.DM(sch.quad[sch.f_index])
        Phi = Phis[0]
        PhiL = ca.SX.sym("Phi_L", 1, N * n_f)  # the Lagrange row, kept apart for the objective
        defects, conts, paths, quad = [], [], [], 0
        for k in range(N):
            cols = list(range(k * n_f, (k + 1) * n_f))
            hk = tf_k[k] * float(self.mesh[k])
            defects.append(ca.vec((Xk[k] @ A - hk * Phi[:nx, cols] @ Wf) / ca.repmat(sx, 1, m)))
            conts.append(Xm[:, k + 1] - (Xk[k] @ end) / sx)
            if nL:
                quad = quad + hk * (PhiL[0, cols] @ quadw)
            if nh:
                pcols = [k * n_f + int(j) for j in sch.path_uindex]
                paths.append(ca.vec(Phi[nx + nL:, pcols] / ca.repmat(path_scale, 1, m)))
        g = [ca.vertcat(*defects), ca.vertcat(*conts)]
        kinds = [("defect", nx * m * N), ("continuity", nx * N)]
        if self.continuous and nu and N > 1:
            g.append(ca.vertcat(*[Csk[k] @ b0 - Csk[k - 1] @ b1 for k in range(1, N)]))
            kinds.append(("control_continuity", nu * (N - 1)))
        if nh:
            g.append(ca.vertcat(*paths))
            kinds.append(("path", nh * m * N))
            g.append(ca.vec(Phis[1] / ca.repmat(path_scale, 1, pts.size)))
            kinds.append(("path_mesh", nh * pts.size))
        if self.nh_coef:
            g.append(self._coefficient_paths(Ck, Xk))
            kinds.append(("path_coef", self.nh_coef * N))
        x0, xf = Xm[:, 0] * sx, Xm[:, N] * sx
        gb = [gf(tf, x0, xf, p) / ca.DM(s) for gf, (_, _, s) in zip(self._terms, self._term_bounds)]
        if gb:
            g.append(ca.vertcat(*gb))
            kinds.append(("terminal", sum(v.numel() for v in gb)))
        if self.stage_tf:
            g.append(ca.vertcat(*[(tfs[k + 1] - tfs[k]) / self.st for k in range(N)]))
            kinds.append(("tf_continuity", N))
        obj = self.ocp.objective
        value = obj.time_weight * tf + obj.lagrange_weight * quad
        if self._M is not None:
            value = value + self._M(tf, x0, xf, p)
        J = obj.sign * value + self._rate_penalty(Ck, tf)  # minimised; reported as sign * J
        self.g_kinds = kinds
        self.ng = sum(n for _, n in kinds)
        J_of_Phi = ca.substitute(J, PhiL, Phi[nx:nx + 1, :]) if nL else J
        G = ca.vertcat(J_of_Phi / obj_scale, *g)
        self._outer = dict(w=w, P=P, Phis=Phis, sets=sets, Smats=Smats, G=G, nL=nL, PhiL=PhiL,
                           J_fn=ca.Function("nlp_objective", [w, P, PhiL], [ca.densify(J / obj_scale)]),
                           G_fn=ca.Function("nlp_outer", [w, P, *Phis], [G]))
        self._f_map = self._f.map(N)  # numeric xdot at interval ends

    def _hull_kind(self, h) -> str | None:
        """'u' / 'xu' when ``h`` is imposed on Bernstein coefficients (see __init__), else None."""
        kind = _affine_kind(h)
        if kind == "u":
            return "u" if self.continuous else None  # a held value: the node rows already cover the interval
        # Hermite-Simpson states are not polynomials of the nodes alone; fatrop's stage order
        # places node rows only
        if kind == "xu" and self.sch.name != "hermite-simpson" and self.method.solver != "fatrop":
            return "xu"
        return None

    def _coefficient_paths(self, Ck, Xk):
        """Affine path constraints at every Bernstein coefficient of every interval, scaled.

        ``Ck``: physical control coefficients (nu, nc) per interval; ``Xk``: physical states
        at the nodes ``[0, *tau]`` (nx, K + 1) per interval.
        """
        K = self.sch.nodes.size - 1
        to_bern = ca.DM(np.linalg.inv(bernstein_basis(K, self.sch.nodes)).T)  # node values -> coefficients
        elevate = ca.DM(_elevation(self.nc - 1, K))
        rows = []
        for C, X in zip(Ck, Xk):
            for (Ax, Au, b), (_, _, s), kind in self._coef_paths:
                if kind == "u":
                    H = ca.DM(Au) @ C
                else:
                    H = ca.DM(Ax) @ (X @ to_bern) + ca.DM(Au) @ (C @ elevate)
                n = H.size2()
                rows.append(ca.vec((H + ca.repmat(ca.DM(b), 1, n)) / ca.repmat(ca.DM(s), 1, n)))
        return ca.vertcat(*rows)

    def _rate_penalty(self, Ck, tf):
        """Control-rate penalty from the physical control coefficients ``Ck`` (one place for both modes).

        Continuous controls: the exact ``int w_i udot_i^2 dt`` of the interval polynomials
        (Gauss quadrature with ``degree`` points is exact for the degree 2(d-1) integrand).
        Piecewise constant: ``sum_i w_i sum_k (du_ik)^2 / dt_k`` over consecutive values,
        ``dt_k`` the distance between the interval midpoints.
        """
        w = _vec(self.ocp.objective.control_rate_weights, self.nu, 0.0, "control_rate_weights")
        if not np.any(w != 0):
            return 0
        wd = ca.DM(w)
        if self.continuous:
            sq, wq = np.polynomial.legendre.leggauss(max(self.cb.degree, 1))
            dB = ca.DM(self.cb.derivatives((sq + 1) / 2).T)  # (nc, q) per unit tau
            total = 0
            for k, C in enumerate(Ck):
                hk = tf * float(self.mesh[k])
                dU = C @ dB / hk  # (nu, q) per second
                total = total + ca.dot(wd, (dU**2) @ ca.DM(wq / 2)) * hk
            return total
        if self.N < 2:
            return 0
        U = ca.horzcat(*Ck)
        dt = tf * ca.DM(0.5 * (self.mesh[1:] + self.mesh[:-1])).T
        return ca.sum2(wd.T @ ((U[:, 1:] - U[:, :-1]) ** 2) / dt)

    # ---- derivative modes ----------------------------------------------------------------
    def _mapped(self, fn, npt):
        nthreads = max(int(self.method.threads), 1)
        return fn.map(npt, "thread", nthreads) if nthreads > 1 else fn.map(npt)

    def _build_casadi(self):
        """CasADi's automatic derivatives of the whole NLP (MX graph over mapped point functions)."""
        o, nfix = self._outer, self.nfix
        wm, Pm = ca.MX.sym("w", self.nw), ca.MX.sym("P", nfix + 1)
        vals = []
        for (_, fn, Z), S in zip(o["sets"], o["Smats"]):
            Zm = ca.reshape(ca.mtimes(S, wm), self.nz, Z.size2())
            vals.append(fn.map(Z.size2())(Zm, Pm[:nfix]))
        G = o["G_fn"](wm, Pm, *vals)
        self._w, self._P = wm, Pm
        self._nlp = {"x": wm, "p": Pm, "f": G[0], "g": G[1:]}
        self._J = ca.Function("J", [wm, Pm], [G[0] * Pm[nfix]])

    def _build_structured(self):
        """NLP with derivatives assembled from per-point SX derivatives (see module docstring).

        With the outer function ``G(w, Phi, P)`` linear in the point values (chain rule)::

            jac g  = G_w + G_Phi  J_Phi  S
            hess L = L_ww + S' (sum_p mu_p' d2 phi_p) S + A + A',  A = L_wPhi J_Phi S

        with ``mu = dL/dPhi``. ``J_Phi`` and the point Hessians are block diagonal, computed
        by mapped SX functions of one point, so their cost is linear in the number of
        points and independent of how the points are coupled. ``L_wPhi`` is non-zero only
        in the rows of the variables that multiply point values (tf: ``h = tf * m_k``
        multiplies f), so A needs one vector-Jacobian product per such row and point.
        """
        o, nfix, nz = self._outer, self.nfix, self.nz
        w, P, Phis, sets, Smats, G = o["w"], o["P"], o["Phis"], o["sets"], o["Smats"], o["G"]
        zs, pfs = ca.SX.sym("z", nz), ca.SX.sym("pfix", nfix)
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", self.ng)
        Lag = ca.dot(ca.vertcat(lam_f, lam_g), G)
        gw = ca.gradient(Lag, w)
        jac = ca.jacobian(G[1:], w)
        hess = ca.jacobian(gw, w)
        mus, nus = [], []
        Jsyms, Hsyms, Vsyms, point_fns = [], [], [], []
        Phiv = [ca.vec(Ph) for Ph in Phis]
        for (name, fn, Z), Ph, Pv, S in zip(sets, Phis, Phiv, Smats):
            nphi, npt = Ph.shape
            phi = fn(zs, pfs)
            Jp = ca.jacobian(phi, zs)
            mu = ca.SX.sym("mu", nphi)
            if ca.jacobian(ca.gradient(Lag, Pv), Pv).nnz():
                raise RuntimeError("internal: the outer NLP function must be linear in the point values")
            LwP = ca.jacobian(gw, Pv)
            nr, nu_pts, rows_of = _cross_slots(LwP, nphi, npt)
            nu_sym = ca.SX.sym("nu", nphi, nr)
            Hp = ca.hessian(ca.dot(mu, phi), zs)[0]
            # V = J' nu from the point Jacobian (forward mode): a reverse sweep per row would
            # evaluate the model's second-order pieces again (the CP surrogate's W)
            Vp = ca.mtimes(Jp.T, nu_sym) if nr else ca.SX(nz, 0)
            fJ = ca.Function(f"{name}_jac", [zs, pfs], [phi, Jp], {"cse": True})
            fH = ca.Function(f"{name}_hess", [zs, pfs, mu, nu_sym], [phi, Hp, Vp], {"cse": True})
            point_fns.append((fn, fJ, fH))
            # assembly symbols (nonzeros of the mapped outputs, cast to block-diagonal)
            Jsym = ca.SX.sym(f"J_{name}", ca.repmat(Jp.sparsity(), 1, npt))
            Hsym = ca.SX.sym(f"H_{name}", ca.repmat(Hp.sparsity(), 1, npt))
            Vsym = ca.SX.sym(f"V_{name}", nz, nr * npt)
            Jblk = ca.sparsity_cast(Jsym, ca.diagcat(*[Jp.sparsity()] * npt))
            Hblk = ca.sparsity_cast(Hsym, ca.diagcat(*[Hp.sparsity()] * npt))
            jac = jac + ca.mtimes([ca.jacobian(G[1:], Pv), Jblk, S])
            hess = hess + ca.mtimes([S.T, Hblk, S])
            blk = ca.diagcat(*[ca.Sparsity.dense(nz, 1)] * npt)
            for j in range(nr):
                # point p's slot j couples variable row rows_of[j][p] with the point's inputs
                Vblk = ca.sparsity_cast(ca.vec(Vsym[:, j::nr]), blk)
                pts_j = [q for q in range(npt) if rows_of[j][q] >= 0]
                Rj = ca.DM(ca.Sparsity.triplet(npt, self.nw, pts_j, [rows_of[j][q] for q in pts_j]), 1.0)
                A = ca.mtimes([S.T, Vblk, Rj])
                hess = hess + A + A.T
            mus.append(ca.reshape(ca.gradient(Lag, Pv), nphi, npt))
            nus.append(nu_pts)
            Jsyms.append(Jsym)
            Hsyms.append(Hsym)
            Vsyms.append(Vsym)
        jac_fn = ca.Function("nlp_jac_assembly", [w, P, *Phis, *Jsyms], [G[1:], jac])
        mu_fn = ca.Function("nlp_multipliers", [w, P, lam_f, lam_g], [*mus, *nus])
        hess_fn = ca.Function("nlp_hess_assembly", [w, P, lam_f, lam_g, *Phis, *Hsyms, *Vsyms], [ca.triu(hess)])
        self._assembly = {"jac": jac_fn, "mu": mu_fn, "hess": hess_fn}
        # The objective sees the points only through the Lagrange integrand: give it its
        # own small point function so that f and grad f do not evaluate the dynamics, and
        # assemble grad f by the same chain rule (CasADi's AD of it in the VM took 71 % of
        # the minimum-energy heave's solve time)
        L_point = self._point_function("phi_lagrange", [self._L] if o["nL"] else [])
        if o["nL"]:
            PhiL = o["PhiL"]
            Jexpr = o["J_fn"](w, P, PhiL)
            Lz = L_point(zs, pfs)
            # forward mode (nz directions): reverse mode through the CP call node would also
            # evaluate its second-order piece W, which the gradient does not need
            L_grad = ca.Function("phi_lagrange_grad", [zs, pfs],
                                 [Lz, ca.jtimes(Lz, zs, ca.SX.eye(nz)).T], {"cse": True})
            npt0 = PhiL.size2()
            LG = ca.SX.sym("LG", nz, npt0)
            dJ = ca.repmat(ca.jacobian(Jexpr, PhiL), nz, 1)  # dJ/dL_j, one column per point
            grad = ca.gradient(Jexpr, w) + ca.mtimes(Smats[0].T, ca.vec(LG * dJ))
            gradf_fn = ca.Function("nlp_grad_assembly", [w, P, PhiL, LG], [Jexpr, grad])

        # --- MX wrappers handed to IPOPT
        wm, Pm = ca.MX.sym("w", self.nw), ca.MX.sym("P", nfix + 1)
        lfm, lgm = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", self.ng)
        pm = Pm[:nfix]
        Zs = [ca.reshape(ca.mtimes(S, wm), nz, S.size1() // nz) for S in Smats]
        # every point function (values, Jacobians, Hessians) compiled at once (parallel builds, cached on disk) when jit is on
        # (with the Lagrange integrand and its gradient last)
        flat = [f for trio in point_fns for f in trio] + ([L_point, L_grad] if o["nL"] else [])
        if self.jit:
            flags = OCP_JIT_FLAGS if self.method.jit_flags is None else tuple(self.method.jit_flags)
            # a cached -O1 build is preferred; else -O0 now and -O1 built in the background
            upgrade = upgrade_flags() if self.method.jit_flags is None and jit_flags(flags) == OCP_JIT_FLAGS else None
            comp = jit_many(flat, jit_flags(flags), stats=self.jit_stats, upgrade=upgrade)
            # values keep (VM) derivatives for nlpsol's own once-only uses
            n3 = 3 * len(point_fns)
            flat = [with_vm_derivatives(c, f) if (i % 3 == 0 and i < n3) or i == n3 else c
                    for i, (c, f) in enumerate(zip(comp, flat))]
        if o["nL"]:
            L_point, L_grad = flat[-2:]
        point_fns = [tuple(flat[3 * i:3 * i + 3]) for i in range(len(point_fns))]
        vals, jacs, mu_out = [], [], mu_fn(wm, Pm, lfm, lgm)
        hvals, hblocks, vblocks = [], [], []
        for i, ((fn, fJ, fH), Z) in enumerate(zip(point_fns, Zs)):
            npt = Z.size2()
            vals.append(self._mapped(fn, npt)(Z, pm))
            jacs.append(self._mapped(fJ, npt)(Z, pm))
            phi_h, H_h, V_h = self._mapped(fH, npt)(Z, pm, mu_out[i], mu_out[len(sets) + i])
            hvals.append(phi_h)
            hblocks.append(H_h)
            vblocks.append(V_h)
        Gm = o["G_fn"](wm, Pm, *vals)
        npt0 = Zs[0].size2()
        Lvals = self._mapped(L_point, npt0)(Zs[0], pm) if o["nL"] else ca.MX(1, npt0)
        Jm = ca.densify(o["J_fn"](wm, Pm, Lvals))
        grad_opts = {}
        if o["nL"]:
            Lv2, LGm = self._mapped(L_grad, npt0)(Zs[0], pm)
            fm_, gfm = gradf_fn(wm, Pm, Lv2, LGm)
            grad_opts["grad_f"] = ca.Function("nlp_grad_f", [wm, Pm], [ca.densify(fm_), ca.densify(gfm)],
                                              ["x", "p"], ["f", "grad_f_x"])
        gm, jac_m = jac_fn(wm, Pm, *[a for a, _ in jacs], *[b for _, b in jacs])
        Hm = hess_fn(wm, Pm, lfm, lgm, *hvals, *hblocks, *vblocks)
        self._w, self._P = wm, Pm
        self._nlp = {"x": wm, "p": Pm, "f": Jm, "g": Gm[1:]}
        self._deriv_opts = {
            "jac_g": ca.Function("nlp_jac_g", [wm, Pm], [gm, jac_m], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function("nlp_hess_l", [wm, Pm, lfm, lgm], [Hm], ["x", "p", "lam_f", "lam_g"],
                                    ["hess_gamma_x_x"]),
            **grad_opts,
        }
        self._J = ca.Function("J", [wm, Pm], [Jm * Pm[nfix]])  # unscaled

    # ---- numeric bounds ----------------------------------------------------------------
    def _bounds(self):
        ocp, N, m, sl = self.ocp, self.N, self.sch.n_colloc, self.slices
        lbx, ubx = np.zeros(self.nw), np.zeros(self.nw)
        xl, xu = ocp.x_lb / self.sx, ocp.x_ub / self.sx
        x0l = np.maximum(ocp.x0_lb, ocp.x_lb) / self.sx
        x0u = np.minimum(ocp.x0_ub, ocp.x_ub) / self.sx
        if np.any(x0l > x0u):
            ocp.check_initial_box()  # names the state
        xml, xmu = np.tile(xl, N + 1), np.tile(xu, N + 1)
        xml[: self.nx], xmu[: self.nx] = x0l, x0u
        lbx[sl["xm"]], ubx[sl["xm"]] = xml, xmu
        if self.method.state_bounds == "all":
            lbx[sl["xc"]], ubx[sl["xc"]] = np.tile(xl, m * N), np.tile(xu, m * N)
        else:  # 'mesh': the collocation states free (rockit's NLP; the bounds hold at mesh points only)
            lbx[sl["xc"]], ubx[sl["xc"]] = -np.inf, np.inf
        # every coefficient within the control bounds: the whole polynomial is (convex hull)
        lbx[sl["u"]] = np.tile(ocp.u_lb / self.su, self.nc * N)
        ubx[sl["u"]] = np.tile(ocp.u_ub / self.su, self.nc * N)
        tl, tu = ocp.tf_bounds()
        lbx[sl["tf"]], ubx[sl["tf"]] = tl / self.st, tu / self.st
        lbx[sl["p"]], ubx[sl["p"]] = ocp.p_lb[self.ifree] / self.sp, ocp.p_ub[self.ifree] / self.sp
        lbg, ubg = [], []
        for kind, n in self.g_kinds:
            if kind in ("defect", "continuity", "control_continuity", "tf_continuity"):
                lbg.append(np.zeros(n))
                ubg.append(np.zeros(n))
            elif kind in ("path", "path_mesh"):
                reps = n // self.nh
                lo = np.concatenate([lb / s for lb, _, s in self._path_bounds])
                hi = np.concatenate([ub / s for _, ub, s in self._path_bounds])
                lbg.append(np.tile(lo, reps))
                ubg.append(np.tile(hi, reps))
            elif kind == "path_coef":
                # per interval, per constraint: its rows for every coefficient (column-major vec)
                cols = self._coef_cols
                lo = np.concatenate([np.tile(lb / s, cols[c]) for _, (lb, _, s), c in self._coef_paths])
                hi = np.concatenate([np.tile(ub / s, cols[c]) for _, (_, ub, s), c in self._coef_paths])
                lbg.append(np.tile(lo, self.N))
                ubg.append(np.tile(hi, self.N))
            else:
                lbg.append(np.concatenate([lb / s for lb, _, s in self._term_bounds]))
                ubg.append(np.concatenate([ub / s for _, ub, s in self._term_bounds]))
        self.lbx, self.ubx = lbx, ubx
        self.lbg, self.ubg = np.concatenate(lbg), np.concatenate(ubg)

    def _solver(self, warm: bool) -> ca.Function:
        """IPOPT (or fatrop) solver (cold, or warm-start settings), created lazily and cached."""
        if self.fatrop:
            warm = False  # fatrop has no warm-start options: one solver serves both
        if warm not in self._solvers and self.fatrop:
            self._stage = StageOrder(self)
            self._solvers[warm] = self._stage.solver(self._nlp, fatrop_options(self.method))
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
        """Mesh times (N+1,), collocation times (N, m), control coefficient times, in s.

        The control times are the interval starts (N,) for piecewise-constant controls,
        else the abscissae r/d of the Bernstein coefficients (N, d + 1).
        """
        c, mesh = self.cmesh, self.mesh
        t_mesh = tf * c
        t_col = tf * (c[:-1, None] + mesh[:, None] * self.sch.tau[None, :])
        if self.continuous:
            t_u = tf * (c[:-1, None] + mesh[:, None] * self.cb.greville()[None, :])
        else:
            t_u = t_mesh[:-1]
        return t_mesh, t_col, t_u

    # ---- initial guess -------------------------------------------------------------------
    def _default_controls(self, n):
        u0 = np.clip(np.zeros(self.nu), self.ocp.u_lb, self.ocp.u_ub)
        return np.tile(u0, (n, 1))

    def initial_guess(self, guess=None, params=None) -> np.ndarray:
        """Scaled decision vector from ``None``, a :class:`TrajectoryGuess` or a :class:`Solution`."""
        ocp = self.ocp
        p_guess = np.array(ocp.params if params is None else params, float)
        if isinstance(guess, Solution):
            if guess.nx != self.nx or guess.nu != self.nu:
                raise ValueError("warm-start Solution has different state/control sizes")
            tf = guess.tf
            x_of = guess.state_at
            u_of = guess.control_at
            if params is None and guess.p is not None and np.size(guess.p) == self.npar:
                p_guess[self.ifree] = np.asarray(guess.p, float)[self.ifree]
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
            if params is None and getattr(guess, "p", None) is not None:
                p_guess[self.ifree] = _vec(guess.p, self.npar, 0.0, "TrajectoryGuess.p")[self.ifree]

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
        t_mesh, t_col, _ = self.node_times(tf)
        clipx = lambda v: np.clip(v, ocp.x_lb, ocp.x_ub)  # noqa: E731
        w0 = np.zeros(self.nw)
        xm = clipx(np.atleast_2d(x_of(t_mesh)))
        xm[0] = np.clip(xm[0], np.maximum(ocp.x0_lb, ocp.x_lb), np.minimum(ocp.x0_ub, ocp.x_ub))
        w0[self.slices["xm"]] = (xm / self.sx).ravel()
        xc = clipx(np.atleast_2d(x_of(t_col.ravel())))
        w0[self.slices["xc"]] = (xc / self.sx).ravel()
        if self.nu:
            # coefficients that reproduce the guess at interior points of each interval
            # (exact for a polynomial guess of the same degree), then clipped to the bounds
            s = self.cb.fit_points()
            t_fit = t_mesh[:-1, None] + np.diff(t_mesh)[:, None] * s[None, :]
            vals = np.atleast_2d(u_of(t_fit.ravel())).reshape(self.N, s.size, self.nu)
            coef = np.einsum("rs,ksi->kri", np.linalg.inv(self.cb.values(s)), vals)
            coef = np.clip(coef, ocp.u_lb, ocp.u_ub)
            w0[self.slices["u"]] = (coef.reshape(-1, self.nu) / self.su).ravel()
        w0[self.slices["tf"]] = tf / self.st
        pf = np.clip(p_guess[self.ifree], ocp.p_lb[self.ifree], ocp.p_ub[self.ifree])
        w0[self.slices["p"]] = pf / self.sp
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
            Parameter vector overriding ``ocp.params``: new values of the fixed entries
            (no rebuild needed) and new guesses of the free ones.
        x0 : array_like, optional
            Fixed initial state overriding the problem's initial box.
        warm_start : {'auto', 'primal', 'full'}
            ``'auto'``: full when the guess is a Solution of an identical NLP, else primal.

        Returns
        -------
        Solution
        """
        coarse = self._coarse_start(guess, params, x0)
        if coarse is not None:
            duals = None
            if self.method.coarse_duals and warm_start != "primal":
                duals = transfer_multipliers(self._coarse_nlp, coarse, self)
            sol = self._solve_once(coarse, params, x0, warm_start, duals)
            sol.coarse_iterations, sol.coarse_solve_time = coarse.iterations, coarse.solve_time
            sol.solve_time += coarse.solve_time
            return sol
        return self._solve_once(guess, params, x0, warm_start)

    def _solve_once(self, guess, params, x0, warm_start, duals=None) -> Solution:
        """One IPOPT (or fatrop) solve; ``duals``: (lam_x, lam_g) moved from another mesh."""
        pvals = self.ocp.params.copy() if params is None else _vec(params, self.npar, 0.0, "params")
        lbx, ubx = self.lbx.copy(), self.ubx.copy()
        if x0 is not None:
            x0s = _vec(x0, self.nx, 0.0, "x0") / self.sx
            lbx[: self.nx], ubx[: self.nx] = x0s, x0s
        w0 = np.clip(self.initial_guess(guess, params), lbx, ubx)
        P = pvals[self.ifix]
        if isinstance(guess, Solution) and guess.obj_scale and warm_start != "primal":
            obj_scale = guess.obj_scale
        elif self.obj_scale_user is not None:
            obj_scale = float(self.obj_scale_user)
        else:
            obj_scale = self._auto_objective_scale(w0, P)
        full = (isinstance(guess, Solution) and warm_start in ("auto", "full") and guess.lam_x is not None
                and guess.signature == self.signature(obj_scale))
        if warm_start == "full" and not full:
            raise ValueError("full warm start needs a Solution of the identical NLP")
        args = dict(x0=w0, lbx=lbx, ubx=ubx, lbg=self.lbg, ubg=self.ubg, p=np.append(P, obj_scale))
        warm = full
        if full:
            args.update(lam_x0=guess.lam_x, lam_g0=guess.lam_g)
        elif duals is not None and not self.fatrop:
            args.update(lam_x0=duals[0], lam_g0=duals[1])
            warm = "coarse"
        solver = self._solver(warm=warm)
        self._obj_ref[0] = obj_scale * self.ocp.objective.sign
        if self._callback is not None:
            self._callback.iteration = 0
        with runtime.deferred():  # a signal stops IPOPT through the callback and is raised after it
            if self.fatrop:
                res = self._stage.from_stage(solver(**self._stage.to_stage(args)))
                stats = self._stage.stats(solver)
            else:
                res = solver(**args)
                stats = solver.stats()
        return self._make_solution(res, stats, pvals, obj_scale)

    def _coarse_start(self, guess, params, x0) -> Solution | None:
        """The coarse-mesh optimum to start from (see ``coarse_intervals``), or None."""
        nc = self.method.coarse_intervals
        if nc == "auto":
            no_controls = guess is None or (isinstance(guess, TrajectoryGuess) and guess.u is None)
            nc = AUTO_COARSE_INTERVALS if no_controls and self.nu and self.N >= 2 * AUTO_COARSE_INTERVALS else None
        if not nc or isinstance(guess, Solution) or int(nc) >= self.N:
            return None
        if getattr(self, "_coarse_nlp", None) is None:
            tol = self.method.tol if self.method.coarse_tol is None else float(self.method.coarse_tol)
            opts = {**(self.method.ipopt_options or {}), **(self.method.coarse_ipopt_options or {})}
            self._coarse_nlp = CollocationNLP(self.ocp, replace(self.method, mesh=uniform_mesh(int(nc)),
                                                                intervals=int(nc), coarse_intervals=None,
                                                                progress=None, tol=tol, ipopt_options=opts))
        pre = self._coarse_nlp.solve(guess, params, x0)
        return pre if pre.success or pre.status == ACCEPTABLE else None  # a start need not be optimal

    def _auto_objective_scale(self, w0, pfix) -> float:
        """|J| at the initial guess, clipped to [1e-2, 1e6] (1 when the guess gives ~0)."""
        J0 = abs(float(self._J(w0, np.append(pfix, 1.0))))
        return float(np.clip(J0, 1e-2, 1e6)) if np.isfinite(J0) and J0 > 1e-6 else 1.0

    def _make_solution(self, res, stats, pvals, obj_scale) -> Solution:
        N, nx, nu, m, sl = self.N, self.nx, self.nu, self.sch.n_colloc, self.slices
        w = np.asarray(res["x"]).ravel()
        tf = float(w[sl["tf"]][0] * self.st)
        p = np.array(pvals, float)
        p[self.ifree] = w[sl["p"]] * self.sp
        x_mesh = w[sl["xm"]].reshape(N + 1, nx) * self.sx
        x_col = w[sl["xc"]].reshape(N, m, nx) * self.sx
        uflat = w[sl["u"]].reshape(-1, nu) * self.su if nu else np.zeros((N * self.nc, 0))
        u = uflat.reshape(N, self.nc, nu) if self.continuous else uflat.reshape(N, nu)
        t_mesh, t_col, t_u = self.node_times(tf)
        # xdot at both ends of each interval with that interval's control (HS interpolation)
        if self.continuous:
            u_s = np.einsum("r,kri->ki", self.cb.values([0.0])[0], u)
            u_e = np.einsum("r,kri->ki", self.cb.values([1.0])[0], u)
        else:
            u_s = u_e = u
        f0 = np.asarray(self._f_map(t_mesh[:-1], x_mesh[:-1].T, u_s.T, p, tf)).T
        f1 = np.asarray(self._f_map(t_mesh[1:], x_mesh[1:].T, u_e.T, p, tf)).T
        time_fn = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
        status = str(stats.get("return_status", "unknown"))
        # IPOPT (and CasADi's success flag) count Solved_To_Acceptable_Level as solved: it is
        # not, unless the method allows it
        success = bool(stats.get("success", False)) and (status != ACCEPTABLE or self.method.accept_acceptable)
        sol = Solution(
            status=status,
            success=success,
            objective=float(res["f"]) * obj_scale * self.ocp.objective.sign,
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
            jit_compile_time=float(self.jit_stats["compile_s"]),
            state_names=list(self.ocp.state_names),
            control_names=list(self.ocp.control_names),
            p=p,
            param_names=list(self.ocp.param_names),
            control_basis=self.cb.kind,
            control_degree=self.cb.degree,
        )
        viol = path_violations(sol, self.ocp.path, self._all_paths, self.method.check_points_per_interval)
        sol.path_violations = viol
        sol.path_violation_max = max(viol.values(), default=0.0)
        return sol


def _cross_slots(LwP: ca.SX, nphi: int, npt: int):
    """Per-point rows of the cross term ``L_wPhi`` (variables that multiply point values).

    ``LwP`` (nw, nphi * npt), point p's values in columns ``p * nphi ...``. With one tf
    every point meets the same rows (tf, free parameters); with one tf copy per mesh point
    (``tf_layout='stage'``) each point meets its own interval's copy only. Returns ``q``,
    the most rows any point meets; ``nu`` (nphi, q * npt), column ``p * q + j`` the
    point's j-th row of ``LwP`` transposed (zero where the point has fewer rows); and
    ``rows[j][p]``, that row's index (-1: none).
    """
    r, c = (np.asarray(v, int) for v in LwP.sparsity().get_triplet())
    pt = c // nphi
    per_point = [sorted(set(r[pt == q].tolist())) for q in range(npt)]
    nr = max((len(v) for v in per_point), default=0)
    rows = [[v[j] if j < len(v) else -1 for v in per_point] for j in range(nr)]
    if not nr:
        return 0, ca.SX(nphi, 0), rows
    slot = np.array([per_point[q].index(int(rr)) for rr, q in zip(r, pt)], int)
    ii, jj = (c % nphi), pt * nr + slot
    order = np.lexsort((ii, jj))  # column-major: the order of the target's nonzeros
    sp = ca.Sparsity.triplet(nphi, nr * npt, ii[order].tolist(), jj[order].tolist())
    return nr, ca.SX(sp, LwP.nz[order.tolist()]), rows


def _symbols(h: ca.Function):
    syms = {h.name_in(i): ca.SX.sym(h.name_in(i), h.sparsity_in(i)) for i in range(h.n_in())}
    return syms, h(*syms.values())


def _affine_kind(h: ca.Function) -> str | None:
    """'u' when the path constraint ``h(t, x, u, p, tf)`` is ``A u + b``, 'xu' when it is
    ``A_x x + A_u u + b`` depending on x (constant A, b; no t, p or tf), else None."""
    syms, out = _symbols(h)
    x, u = syms["x"], syms["u"]
    others = ca.vertcat(*[v for k, v in syms.items() if k not in ("x", "u")])
    xu = ca.vertcat(x, u)
    if not xu.numel() or ca.depends_on(out, others) or not ca.is_linear(out, xu):
        return None
    if x.numel() and ca.depends_on(out, x):
        return "xu"
    return "u" if u.numel() and ca.depends_on(out, u) else None


def _affine_coefficients(h: ca.Function):
    """(A_x, A_u, b) of an affine path constraint ``h = A_x x + A_u u + b`` (numpy)."""
    syms, out = _symbols(h)
    x, u = syms["x"], syms["u"]
    zero = [ca.SX.zeros(v.sparsity()) for v in (x, u)]
    b = np.asarray(ca.evalf(ca.substitute([out], [x, u], zero)[0])).ravel()
    Ax = np.asarray(ca.evalf(ca.jacobian(out, x))) if x.numel() else np.zeros((b.size, 0))
    Au = np.asarray(ca.evalf(ca.jacobian(out, u))) if u.numel() else np.zeros((b.size, 0))
    return Ax, Au, b


def _elevation(d: int, K: int) -> np.ndarray:
    """Degree elevation of Bernstein coefficients from degree d to K >= d, shape (d + 1, K + 1)."""
    from math import comb

    E = np.zeros((d + 1, K + 1))
    for i in range(d + 1):
        for j in range(i, i + K - d + 1):
            E[i, j] = comb(d, i) * comb(K - d, j - i) / comb(K, j)
    return E
