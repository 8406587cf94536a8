"""OCP benchmark cases for ``python -m cyclo_ocp.bench`` (run on demand, never by the tests).

Each shipped OCP (``heave``, ``uturn``, ``heave_sp``, ``uturn_sp``) at N = 25, 50, 100
Radau-3 intervals is solved once with :class:`cyclo_ocp.ocp.DirectCollocation` and, in the
same run, with the same model, bounds, terminal set, mesh, initial guess and IPOPT
options set up in rockit (``rockit.DirectCollocation(N, degree=3, scheme='radau')``,
``expand=True``), if rockit is installed (``pip install rockit-meco``, the ``peers``
extra); otherwise the rockit half of a case is reported as ``skipped``.

Reported per solver: IPOPT iterations, solve time (IPOPT ``t_wall_total``), time per
iteration, time in NLP function/derivative evaluations (``t_wall_nlp_*``) and the rest
(linear algebra and IPOPT itself), the transcription/build time, tf and the status; and
the ratios ours / rockit. The ``ocp_surrogate_share`` case solves the CP heave at N = 50
with the real CP surrogate and with a small stand-in force map (profiling only) to show
how much of the evaluation time the surrogate takes.

Ours starts from the problem's coarse-mesh optimum (``ocp.mesh.coarse_intervals``, 10 by
default), as the solve command does; ``ours_iterations`` counts both meshes,
``ours_fine_iterations`` the N-interval one, and ``ours_per_iter_ms`` is per fine
iteration (the same mesh as rockit's). ``ocp_per_iteration_<problem>`` solves ours at
N = 25, 50, 100, 200 (cost per iteration against N).

Interleaved ratios (issue 22): after the single solves above, ours (``-O1``) and rockit
solve again in alternation (``CYCLO_OCP_BENCH_PAIRS`` pairs, default 3; ours first, then
rockit first), and ``interleaved_speedup_over_rockit_*`` reports rockit's time over ours per
pair (median, min, max, quartiles): a change of load hits both halves of a pair.
Environment: ``CYCLO_OCP_BENCH_SET`` applies ``--set`` overrides to every problem file
(:func:`bench_sets`); ``CYCLO_OCP_BENCH_JIT=0`` solves ours without compiling the point functions
(default: compiled on a private empty cache, so ``ours_build_s`` is the first-run build;
``CYCLO_OCP_BENCH_WARM=1`` uses the shared cache instead).
"""

from __future__ import annotations

import os
import time
from functools import partial
from pathlib import Path

import numpy as np

PROBLEMS = ("heave", "uturn", "heave_sp", "uturn_sp")
SIZES = (25, 50, 100)
ROOT = Path(__file__).resolve().parents[2]


# --------------------------------------------------------------------------- set-up
def problem_setup(name: str, force_map=None):
    """(problem, prepared, OCP, initial guess) of a shipped problem, as ``solve`` builds them.

    ``force_map`` replaces the CP surrogate (profiling only).
    """
    from ..spec.loading import load_problem
    from ..spec.prepare import prepare
    from ..spec.solve import build_ocp

    where = str(ROOT / "problems" / f"{name}.yaml")
    problem = load_problem(where, bench_sets())
    prep = prepare(problem, where)
    if force_map is not None:
        from dataclasses import replace as dc_replace

        from ..vehicle.model import build_model
        prep = dc_replace(prep, model=build_model(prep.model.config, force_map=force_map))
    ocp, guess = build_ocp(problem, prep, where)
    return problem, prep, ocp, guess


def bench_sets() -> list[str]:
    """``--set`` overrides of every OCP case's problem file from ``CYCLO_OCP_BENCH_SET``
    (``;``-separated, e.g. ``ocp.mesh.tf_layout=stage;ocp.mesh.coarse_duals=true``): an
    option measured against rockit in the same run. Rockit gets the same ``ocp.ipopt``."""
    return [v.strip() for v in os.environ.get("CYCLO_OCP_BENCH_SET", "").split(";") if v.strip()]


def stand_in_force_map(omega, phase, vx, vz):
    """A small smooth CP force map (thrust ~ omega^2 along the phase, linear drag, cubic
    power), for profiling the transcription without the surrogate. Not a model of the CP."""
    import casadi as ca

    # magnitudes of the shipped surrogate at rest: |F| ~ 0.25 omega^2 N, P ~ 0.02 |omega|^3 W
    k, c, kp = 0.25, 2.5, 0.02
    s = ca.sqrt(omega**2 + 1.0)
    fx = k * omega * s * ca.sin(phase) + c * s * vx
    fz = -k * omega * s * ca.cos(phase) + c * s * vz
    power = kp * (s**3 - 1.0)
    return fx, fz, power


def _ipopt_options(problem) -> dict:
    return dict(problem.ocp.ipopt)


def _split(stats: dict) -> tuple[float, float]:
    total = float(stats.get("t_wall_total", np.nan))
    fn = float(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp")))
    return total, fn


# --------------------------------------------------------------------------- the two solvers
def solve_ours(ocp, guess, problem, N: int, jit: bool | None = None, coarse: int | None | str = "problem",
               ipopt: dict | None = None, resolver: list | None = None) -> dict:
    """Solve with cyclo_ocp's DirectCollocation; a flat dict of figures (prefix ``ours_``).

    ``coarse``: intervals of the coarse-mesh start (default: the problem's
    ``ocp.mesh.coarse_intervals``; None: off). Its build is part of ``ours_build_s``, its
    solve of ``ours_solve_s``; ``ours_iterations`` counts both meshes,
    ``ours_fine_iterations`` the N-interval mesh alone. ``ipopt``: extra IPOPT options.
    ``resolver`` (a list): gets a callable that solves the same NLP again from the same
    guess and returns its solve time (s), for the interleaved ratios.
    """
    from ..ocp.transcription import DirectCollocation

    if jit is None:
        jit = os.environ.get("CYCLO_OCP_BENCH_JIT", "1") != "0"
    m = problem.ocp.mesh
    nc = m.coarse_intervals if coarse == "problem" else coarse
    opts = {**_ipopt_options(problem), **(ipopt or {})}
    method = DirectCollocation(intervals=N, scheme="radau", degree=3, controls=m.controls, jit=jit,
                               coarse_intervals=nc, ipopt_options=opts or None, coarse_tol=m.coarse_tol,
                               coarse_ipopt_options=dict(m.coarse_ipopt) or None, coarse_duals=m.coarse_duals,
                               tf_layout=m.tf_layout, state_bounds=m.state_bounds)
    t0 = time.perf_counter()
    nlp = method.transcribe(ocp)
    build = time.perf_counter() - t0
    t1 = time.perf_counter()
    sol = nlp.solve(guess)
    wall = time.perf_counter() - t1
    coarse_nlp = getattr(nlp, "_coarse_nlp", None)
    if coarse_nlp is not None:
        build += coarse_nlp.build_time
    fine_fn = sol.function_time
    if resolver is not None:
        resolver.append(lambda: nlp.solve(guess).solve_time)
    it = sol.iterations + sol.coarse_iterations
    return {"ours_status": sol.status, "ours_iterations": it, "ours_fine_iterations": sol.iterations,
            "ours_coarse_intervals": nc if sol.coarse_iterations else 0, "ours_solve_s": sol.solve_time,
            "ours_per_iter_ms": 1e3 * (sol.solve_time - sol.coarse_solve_time) / max(sol.iterations, 1),
            "ours_fn_s": fine_fn, "ours_rest_s": sol.solve_time - sol.coarse_solve_time - fine_fn,
            "ours_build_s": build, "ours_jit_compile_s": sol.jit_compile_time, "ours_tf_s": sol.tf,
            "ours_objective": sol.objective, "ours_jit": bool(nlp.jit), "ours_solve_wall_s": wall,
            "ours_jit_flags": nlp.jit_stats.get("flags")}


def rockit_available() -> bool:
    try:
        import rockit  # noqa: F401
    except ImportError:
        return False
    return True


def solve_rockit(ocp, guess, problem, N: int, resolver: list | None = None) -> dict:
    """The same OCP in rockit (Radau-3 collocation, IPOPT, expanded NLP); prefix ``rockit_``.
    ``resolver``: as for :func:`solve_ours` (rockit solves again from the guess it was given)."""
    import casadi as ca
    import rockit

    from ..ocp.transcription import DirectCollocation

    if ocp.actuators is not None or ocp.objective.control_rate_weights is not None:
        raise NotImplementedError("rockit comparison covers plain vehicle OCPs only")
    # the same initial guess: ours interpolated onto the mesh (states at mesh points,
    # controls at interval midpoints); rockit seeds its collocation states from the mesh.
    t0 = time.perf_counter()
    sc = ocp.resolved_scaling()
    free = ocp.free_time
    tl, tu = ocp.tf_bounds()
    tf0 = ocp.tf_initial() if guess is None or getattr(guess, "tf", None) is None else float(np.clip(guess.tf, tl, tu))
    roc = rockit.Ocp(T=rockit.FreeTime(tf0) if free else tl)
    x = roc.state(ocp.nx, scale=ca.DM(sc.x))
    u = roc.control(ocp.nu, scale=ca.DM(sc.u))
    p = ca.DM(ocp.params)
    f = ocp.dynamics_function()
    roc.set_der(x, f(x, u, p))
    x0 = ocp.x0_lb
    roc.subject_to(roc.at_t0(x) == x0)
    for i in range(ocp.nx):
        lo, hi = ocp.x_lb[i], ocp.x_ub[i]
        if np.isfinite(lo) and np.isfinite(hi):
            roc.subject_to(lo <= (x[i] <= hi), include_first=False)
        elif np.isfinite(lo):
            roc.subject_to(x[i] >= lo, include_first=False)
        elif np.isfinite(hi):
            roc.subject_to(x[i] <= hi, include_first=False)
    for i in range(ocp.nu):
        lo, hi = ocp.u_lb[i], ocp.u_ub[i]
        if lo == hi:
            roc.subject_to(u[i] == lo)
        elif np.isfinite(lo) and np.isfinite(hi):
            roc.subject_to(lo <= (u[i] <= hi))
        elif np.isfinite(lo):
            roc.subject_to(u[i] >= lo)
        elif np.isfinite(hi):
            roc.subject_to(u[i] <= hi)
    for con, g in zip(ocp.terminal, ocp.terminal_functions()):
        n = g.numel_out(0)
        lb = np.broadcast_to(np.asarray(con.lb, float), (n,))
        ub = np.broadcast_to(np.asarray(con.ub, float), (n,))
        val = roc.at_tf(g(x, p))
        for j in range(n):
            if lb[j] == ub[j]:
                roc.subject_to(val[j] == lb[j])
            else:
                roc.subject_to(lb[j] <= (val[j] <= ub[j]))
    for con, h in zip(ocp.path, ocp.path_functions()):
        n = h.numel_out(0)
        lb = np.broadcast_to(np.asarray(con.lb, float), (n,))
        ub = np.broadcast_to(np.asarray(con.ub, float), (n,))
        val = h(x, u, p)
        for j in range(n):
            roc.subject_to(lb[j] <= (val[j] <= ub[j]))
    if free:
        roc.subject_to(tl <= (roc.T <= tu))
    obj = ocp.objective
    J = obj.time_weight * roc.T if obj.time_weight else 0
    L = ocp.lagrange_function()
    if L is not None:
        J = J + obj.lagrange_weight * roc.integral(L(x, u, p))
    M = ocp.mayer_function()
    if M is not None:
        J = J + M(roc.T, roc.at_tf(x), p)
    roc.add_objective(J)
    roc.method(rockit.DirectCollocation(N=N, degree=3, scheme="radau"))
    opts = {"ipopt." + k: v for k, v in _ipopt_options(problem).items()}
    opts.update({"expand": True, "print_time": False, "record_time": True, "ipopt.print_level": 0, "ipopt.sb": "yes",
                 "ipopt.tol": 1e-8, "ipopt.max_iter": 3000, "ipopt.linear_solver": "mumps"})
    roc.solver("ipopt", opts)
    if guess is not None:
        t_mesh = tf0 * np.linspace(0.0, 1.0, N + 1)
        span = guess.t[-1] - guess.t[0] if guess.t[-1] > guess.t[0] else 1.0
        ts = np.asarray(guess.t, float)
        xs = np.asarray(guess.x, float).reshape(ts.size, ocp.nx)
        tq = ts[0] + t_mesh / tf0 * span
        X0 = np.column_stack([np.interp(tq, ts, xs[:, j]) for j in range(ocp.nx)])
        X0 = np.clip(X0, ocp.x_lb, ocp.x_ub)
        # (rockit 0.6.7 cannot take a numeric state matrix for collocation: use x0(t))
        interp = ca.interpolant("x_guess", "linear", [t_mesh], X0.ravel().tolist())
        roc.set_initial(x, interp(roc.t))
        if guess.u is not None:
            us = np.asarray(guess.u, float).reshape(ts.size, ocp.nu)
            tm = ts[0] + 0.5 * (t_mesh[:-1] + t_mesh[1:]) / tf0 * span
            U0 = np.column_stack([np.interp(tm, ts, us[:, j]) for j in range(ocp.nu)])
            roc.set_initial(u, np.clip(U0, ocp.u_lb, ocp.u_ub).T)
    sol = roc.solve_limited()
    wall = time.perf_counter() - t0
    if resolver is not None:
        resolver.append(lambda: float(roc.solve_limited().stats.get("t_wall_total", np.nan)))
    st = sol.stats
    total, fn = _split(st)
    it = int(st.get("iter_count", -1))
    tf = float(sol.value(roc.T)) if free else tl
    return {"rockit_status": str(st.get("return_status")), "rockit_iterations": it, "rockit_solve_s": total,
            "rockit_per_iter_ms": 1e3 * total / max(it, 1), "rockit_fn_s": fn, "rockit_rest_s": total - fn,
            "rockit_build_s": wall - total, "rockit_tf_s": tf}


# --------------------------------------------------------------------------- cases
def _cold_cache():
    """A private, empty JIT cache (first-run build times), unless CYCLO_OCP_BENCH_WARM=1."""
    import contextlib
    import tempfile

    from ..ocp import jit as jitmod

    @contextlib.contextmanager
    def ctx():
        if os.environ.get("CYCLO_OCP_BENCH_WARM") == "1":
            yield
            return
        old = jitmod.JIT_CACHE
        with tempfile.TemporaryDirectory() as tmp:
            jitmod.JIT_CACHE = Path(tmp)
            try:
                yield
            finally:
                jitmod.JIT_CACHE = old
    return ctx()


def bench_ocp(name: str, N: int) -> dict:
    """One problem at N Radau-3 intervals: ours and (if installed) rockit, side by side.

    Ours is built on an empty JIT cache (``ours_build_s`` includes the first-run ``-O0``
    compile, ``ours_jit_compile_s``); ``ours_build_cached_s`` is the same build again (cache
    hit). The first build starts the background ``-O1`` upgrade (:mod:`cyclo_ocp.ocp.jit`);
    after waiting for it (``ours_upgrade_wait_s``, from the end of the first solve) the
    same problem is built and solved again from the same guess on the ``-O1`` libraries
    (``ours_O1_*``): what every later solve of the problem (a replan) costs.
    """
    from ..ocp import jit as jitmod
    from ..ocp.transcription import DirectCollocation

    problem, prep, ocp, guess = problem_setup(name)
    out = {"case": f"ocp_{name}_N{N}", "N": N}
    if bench_sets():
        out["problem_sets"] = "; ".join(bench_sets())
    with _cold_cache():
        out.update(solve_ours(ocp, guess, problem, N))
        t0 = time.perf_counter()
        DirectCollocation(intervals=N, controls=problem.ocp.mesh.controls).transcribe(ocp)
        out["ours_build_cached_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        jitmod.wait_for_upgrades(timeout=900.0)
        out["ours_upgrade_wait_s"] = time.perf_counter() - t0
        ours_again = []
        again = solve_ours(ocp, guess, problem, N, resolver=ours_again)
        for k in ("status", "iterations", "solve_s", "per_iter_ms", "fn_s", "rest_s", "build_s", "tf_s"):
            out[f"ours_O1_{k}"] = again[f"ours_{k}"]
        out["ours_O1_flags"] = again.get("ours_jit_flags")
    if not rockit_available():
        out["rockit"] = "skipped (rockit not installed: pip install rockit-meco)"
        return out
    rockit_again = []
    try:
        out.update(solve_rockit(ocp, guess, problem, N, resolver=rockit_again))
    except Exception as exc:  # report, do not abort the whole bench run
        out["rockit"] = f"failed: {type(exc).__name__}: {exc}"[:200]
        return out
    out.update(interleaved_ratio(ours_again[0], rockit_again[0]))
    out["ratio_solve_ours_over_rockit"] = out["ours_solve_s"] / out["rockit_solve_s"]
    out["ratio_per_iter_ours_over_rockit"] = out["ours_per_iter_ms"] / out["rockit_per_iter_ms"]
    out["ratio_total_ours_over_rockit"] = (out["ours_solve_s"] + out["ours_build_s"]) / \
        (out["rockit_solve_s"] + out["rockit_build_s"])
    out["ratio_O1_solve_ours_over_rockit"] = out["ours_O1_solve_s"] / out["rockit_solve_s"]
    return out


def interleaved_ratio(ours, peer, pairs: int | None = None) -> dict:
    """Ours (on the ``-O1`` libraries) and rockit solved again in alternation, ``pairs`` times
    (``CYCLO_OCP_BENCH_PAIRS``, default 3): rockit's solve time over ours per pair, its
    median and spread (:mod:`cyclo_ocp.benchmarks.interleave`)."""
    from .interleave import alternate, spread

    pairs = int(os.environ.get("CYCLO_OCP_BENCH_PAIRS", "3")) if pairs is None else pairs
    if pairs < 1:
        return {}
    t_ours, t_peer = alternate(ours, peer, pairs)
    out = {"interleaved_ours_solve_s": " ".join(f"{v:.3g}" for v in t_ours),
           "interleaved_rockit_solve_s": " ".join(f"{v:.3g}" for v in t_peer)}
    out.update(spread([p / o for o, p in zip(t_ours, t_peer)], "interleaved_speedup_over_rockit"))
    return out


def bench_surrogate_share(N: int = 50) -> dict:
    """CP heave at N: evaluation time with the real surrogate vs a small stand-in force map."""
    out = {"case": f"ocp_surrogate_share_N{N}"}
    for tag, fmap in (("surrogate", None), ("stand_in", stand_in_force_map)):
        problem, prep, ocp, guess = problem_setup("heave", force_map=fmap)
        r = solve_ours(ocp, guess, problem, N)
        out.update({f"{tag}_iterations": r["ours_iterations"], f"{tag}_solve_s": r["ours_solve_s"],
                    f"{tag}_fn_s": r["ours_fn_s"], f"{tag}_per_iter_ms": r["ours_per_iter_ms"],
                    f"{tag}_fn_per_iter_ms": 1e3 * r["ours_fn_s"] / max(r["ours_iterations"], 1)})
    out["surrogate_share_of_fn_per_iter"] = 1.0 - out["stand_in_fn_per_iter_ms"] / out["surrogate_fn_per_iter_ms"]
    return out


def bench_per_iteration(name: str, sizes=(25, 50, 100, 200)) -> dict:
    """Ours only, N = 25 ... 200: cost per fine-mesh iteration, split into evaluations and
    the rest (linear algebra, IPOPT), against N (linear would keep ``per_iter_over_N``)."""
    from ..ocp import jit as jitmod
    from ..ocp.transcription import DirectCollocation

    problem, prep, ocp, guess = problem_setup(name)
    out = {"case": f"ocp_per_iteration_{name}"}
    # the point functions do not depend on N: build them once and let the background -O1
    # upgrade finish, so that every N runs on the same libraries
    DirectCollocation(intervals=sizes[0], controls=problem.ocp.mesh.controls).transcribe(ocp)
    jitmod.wait_for_upgrades(timeout=900.0)
    for N in sizes:
        r = solve_ours(ocp, guess, problem, N)
        it = max(r["ours_fine_iterations"], 1)
        out.update({f"N{N}_status": r["ours_status"], f"N{N}_iterations": r["ours_iterations"],
                    f"N{N}_fine_iterations": r["ours_fine_iterations"], f"N{N}_solve_s": r["ours_solve_s"],
                    f"N{N}_per_iter_ms": r["ours_per_iter_ms"], f"N{N}_fn_per_iter_ms": 1e3 * r["ours_fn_s"] / it,
                    f"N{N}_rest_per_iter_ms": 1e3 * r["ours_rest_s"] / it, f"N{N}_tf_s": r["ours_tf_s"],
                    f"N{N}_jit_flags": r["ours_jit_flags"]})
    n0 = sizes[0]
    for N in sizes:
        out[f"N{N}_per_iter_over_N{n0}"] = out[f"N{N}_per_iter_ms"] / out[f"N{n0}_per_iter_ms"]
    return out


def bench_cases() -> dict:
    """name -> zero-argument callable returning a flat dict (see :mod:`cyclo_ocp.bench`)."""
    cases = {f"ocp_{p}_N{n}": partial(bench_ocp, p, n) for p in PROBLEMS for n in SIZES}
    cases["ocp_surrogate_share"] = bench_surrogate_share
    for p in PROBLEMS:
        cases[f"ocp_per_iteration_{p}"] = partial(bench_per_iteration, p)
    return cases
