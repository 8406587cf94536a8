"""Closed-loop MPC benchmark for ``python -m cyclo_ocp.bench``: our NMPC step against do-mpc.

``mpc_station_keeping``: the controller's wall time per sample on the shipped
station-keeping scenario (problems/station_keeping.yaml, 20 intervals of 0.25 s, real-time
iteration), then, in the same run, do-mpc on the same model (the controller's CasADi model
with per-CP Cartesian controls, the estimated current as a parameter), the same horizon,
sample time, quadratic cost and control bounds, set up as its documentation shows
(``do_mpc.model.Model``, ``do_mpc.controller.MPC`` with its default orthogonal collocation
and IPOPT), stepped on the same plant from the same start. The ratio of the medians is the
figure. The same 30 s with the frozen-Jacobian sensitivities are reported as ``frozen_*``.
Without do-mpc (``pip install do-mpc``, the ``peers`` extra) the peer half is
skipped with a message.

Interleaved (issue 22: ratios that hold on a shared machine). The do-mpc steps run inside
our loop, one after every block of our steps (``block = our steps // peer steps``), so each
do-mpc step is paired with the median of our steps just before it, and the ratio is
reported per pair (``interleaved_do_mpc_ratio_*``: median, min, max, quartiles; do-mpc's
cold first step excluded). The C library (``mpc.backend: c``) is timed on every step of
the same loop from the same plan and inputs as the Python step, in alternating order
(``c_step_*``, ``interleaved_python_over_c_*``), and its controls are compared with the
Python step's (``c_max_control_difference``).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PROBLEM = ROOT / "problems" / "station_keeping.yaml"


def _parts(duration_s: float, sets=()):
    from ..nmpc import scenario
    from ..spec.loading import load_problem

    problem = load_problem(PROBLEM, [f"mpc.duration_s={duration_s}", "mpc.settling_s=0", *sets])
    return scenario.build_loop(problem, str(PROBLEM))


def _ours(duration_s: float, sets=(), parts=None, progress=None, step_times=None):
    """Our loop; ``step_times`` (a list) replaces the loop's own step times (the C shadow
    wraps the controller, so the loop's clock would include it)."""
    from ..nmpc import loop, scenario

    parts = parts or _parts(duration_s, sets)
    res = scenario.run_parts(parts, progress)
    solve = np.asarray(step_times) if step_times is not None else res.solve_s
    st = solve[1:] * 1e3          # the first step carries one-off warm-up
    return parts, res, {
        "nmpc_steps": int(st.size),
        "nmpc_step_median_ms": float(np.median(st)), "nmpc_step_p95_ms": float(np.percentile(st, 95)),
        "nmpc_step_max_ms": float(np.max(st)),
        "nmpc_preparation_median_ms": float(np.median(res.prep_s[1:]) * 1e3),
        "nmpc_linearisation_median_ms": float(np.median(res.lin_s[1:]) * 1e3),
        "nmpc_qp_median_ms": float(np.median(res.qp_s[1:]) * 1e3),
        "nmpc_compiled_jacobian": bool(parts.pm.compiled),
        "target_median_ms": 5.0, "target_p95_ms": 15.0,
        "position_error_rms_whole_run_m": loop.metrics(res, 0.0)["position_error_rms_m"]}


def _do_mpc(parts, steps: int) -> dict:
    stepper = _do_mpc_stepper(parts)
    if isinstance(stepper, dict):
        return stepper
    times = [stepper() for _ in range(steps)]
    return _do_mpc_summary(stepper, times)


def _do_mpc_summary(stepper, times) -> dict:
    import do_mpc

    ts = np.array(times) * 1e3
    return {"do_mpc_version": do_mpc.__version__, "do_mpc_setup_s": stepper.setup_s, "do_mpc_steps": len(ts),
            "do_mpc_step_median_ms": float(np.median(ts)), "do_mpc_step_max_ms": float(np.max(ts)),
            "do_mpc_median_after_first_ms": float(np.median(ts[1:])) if ts.size > 1 else float("nan"),
            "do_mpc_step_times_ms": " ".join(f"{v:.0f}" for v in ts),
            "do_mpc_statuses": ",".join(sorted(set(stepper.statuses)))}


def _do_mpc_stepper(parts):
    """A callable doing one do-mpc step (returns its time in s) on its own copy of the
    model's trajectory, or a dict saying why there is none."""
    try:
        import do_mpc
    except ImportError:
        return {"do_mpc": "skipped: do-mpc is not installed (pip install do-mpc, or the 'peers' extra)"}
    import casadi as ca

    pm, s = parts.pm, parts.controller.s
    N, dt = s.horizon, s.sample_time_s
    model = do_mpc.model.Model("continuous")
    x = model.set_variable("_x", "x", shape=(12, 1))
    u = model.set_variable("_u", "u", shape=(pm.nu, 1))
    cur = model.set_variable("_p", "current", shape=(3, 1))
    p_stage = ca.vertcat(cur, ca.DM.zeros(3), ca.DM.ones(pm.n_cp))
    model.set_rhs("x", pm.f(x, u, p_stage))
    model.setup()
    mpc = do_mpc.controller.MPC(model)
    mpc.settings.n_horizon = N
    mpc.settings.t_step = dt
    mpc.settings.store_full_solution = False
    mpc.settings.supress_ipopt_output()
    ref = parts.reference.states([0.0])[0]
    w = np.concatenate([s.w_position, s.w_attitude, s.w_velocity])
    e = x - ca.DM(ref)
    e[5] = 2 * ca.sin(0.5 * e[5])
    lterm = ca.sum1(ca.DM(w) * e**2)
    mpc.set_objective(lterm=lterm, mterm=s.terminal_factor * lterm)
    c = parts.controller
    mpc.set_rterm(u=s.w_rate / (c.scale * dt) ** 2 * dt)
    mpc.bounds["lower", "_u", "u"] = c.lo
    mpc.bounds["upper", "_u", "u"] = c.hi
    mpc.set_uncertainty_values(current=np.atleast_2d(parts.ekf.current if parts.ekf.z is not None
                                                     else np.zeros(3)).reshape(1, 3))
    t0 = time.perf_counter()
    mpc.setup()
    setup_s = time.perf_counter() - t0
    mpc.x0 = parts.x0.copy()
    mpc.set_initial_guess()
    p_plant = np.concatenate([parts.problem.environment.current_m_s, np.zeros(3), np.ones(pm.n_cp)])

    class Stepper:
        def __init__(self):
            self.xk, self.statuses, self.setup_s = parts.x0.copy(), [], setup_s

        def __call__(self) -> float:
            t1 = time.perf_counter()
            uk = np.asarray(mpc.make_step(self.xk.reshape(-1, 1))).ravel()
            dt_s = time.perf_counter() - t1
            self.statuses.append(str(mpc.solver_stats.get("return_status", "")))
            self.xk = np.array(pm.step(self.xk, uk, p_plant)).ravel()
            return dt_s

    return Stepper()


class _CShadow:
    """Wraps the Python controller's ``control``: on every step the C library runs the same
    step from the same plan and inputs (a copy), the two in alternating order; the Python
    result is the one applied."""

    def __init__(self, parts):
        from ..nmpc.c_backend import c_parts
        from ..nmpc.export import EXPORT_FLAGS
        from ..ocp.jit import jit_flags

        self.py = parts.controller
        self.c, _, self.build = c_parts(self.py, parts.ekf, jit_flags(EXPORT_FLAGS))
        self.c._started = True
        self.orig = self.py.control
        self.py_s, self.c_s, self.du = [], [], []
        self.py.control = self

    def _c_step(self, plan, x_hat, P, Xref, Uref):
        c, py = self.c, self.py
        c._X[:], c._U[:], c.u_prev = plan
        if self.c_s:        # the loop shifts the Python plan only: the C working set follows here
            c.c.lib.cmpc_qp_shift(c.c.ctx)
        c.lo[:], c.hi[:] = py.lo, py.hi
        c.omega_max[:], c.health[:] = py.omega_max, py.health
        t0 = time.perf_counter()
        u, _ = c.control(x_hat, P, Xref, Uref)
        self.c_s.append(time.perf_counter() - t0)
        return u

    def __call__(self, x_hat, P, Xref, Uref=None):
        py = self.py
        plan = (py.X.copy(), py.U.copy(), py.u_prev.copy())
        c_first = len(self.py_s) % 2 == 1
        uc = self._c_step(plan, x_hat, P, Xref, Uref) if c_first else None
        t0 = time.perf_counter()
        u, info = self.orig(x_hat, P, Xref, Uref)
        self.py_s.append(time.perf_counter() - t0)
        if not c_first:
            after = (py.X.copy(), py.U.copy(), py.u_prev.copy())
            uc = self._c_step(plan, x_hat, P, Xref, Uref)
            py.X[:], py.U[:], py.u_prev = after
        if u is not None and uc is not None:
            self.du.append(float(np.max(np.abs(u - uc))))
        return u, info


def bench_mpc_station_keeping(duration_s: float = 30.0, peer_steps: int = 10) -> dict:
    from .interleave import spread

    parts = _parts(duration_s)
    n_steps = int(round(duration_s / parts.controller.s.sample_time_s))
    shadow = _CShadow(parts)
    stepper = _do_mpc_stepper(parts)
    peer_times, pair_ours = [], []
    block = max(1, n_steps // max(peer_steps, 1))

    def progress(k, n):   # after our step k: one do-mpc step per block of ours (interleaved)
        if isinstance(stepper, dict) or k % block or len(peer_times) >= peer_steps:
            return
        peer_times.append(stepper())
        pair_ours.append(float(np.median(shadow.py_s[max(1, k - block):k])) if k > 1 else float("nan"))

    _, res, out = _ours(duration_s, parts=parts, progress=progress, step_times=shadow.py_s)
    out["case"] = "mpc_station_keeping_N20_dt0.25"
    c_ms = np.asarray(shadow.c_s[1:]) * 1e3
    py_ms = np.asarray(shadow.py_s[1:]) * 1e3
    out.update({"c_step_median_ms": float(np.median(c_ms)), "c_step_p95_ms": float(np.percentile(c_ms, 95)),
                "c_step_max_ms": float(np.max(c_ms)), "c_library_flags": shadow.build.get("flags", "cached"),
                "c_max_control_difference": float(max(shadow.du)) if shadow.du else float("nan"),
                "target_c_median_ms": 1.0, "target_c_over_python": 0.3})
    out.update(spread(py_ms / c_ms, "interleaved_python_over_c"))
    _, _, frozen = _ours(duration_s, ["mpc.sensitivities=frozen"])
    out.update({"frozen_" + k: v for k, v in frozen.items() if k.startswith("nmpc_step")})
    if isinstance(stepper, dict):
        out.update(stepper)
        return out
    peer = _do_mpc_summary(stepper, peer_times)
    out.update(peer)
    out["speedup_over_do_mpc"] = peer["do_mpc_step_median_ms"] / out["nmpc_step_median_ms"]
    out["speedup_over_do_mpc_after_first"] = peer["do_mpc_median_after_first_ms"] / out["nmpc_step_median_ms"]
    out["target_speedup"] = 500.0
    # per pair: a do-mpc step over the median of our steps just before it (its cold first step left out)
    out.update(spread([p / o for p, o in zip(peer_times[1:], pair_ours[1:])], "interleaved_do_mpc_ratio"))
    return out


class _StepVariants:
    """Wraps the Python controller's ``control``: on every step of the loop each variant runs
    the same step from the same plan and inputs, in an order rotated step by step; the
    ``default`` variant's result is the one applied.

    Variants: ``legacy``, the step as it was before the direct QP (CasADi's conic('daqp') with
    its numpy -> DM conversions, the linearisation's outputs converted from DM: the same
    iterates, bit for bit); ``default``; ``warm`` (``mpc.qp_warm_start``, its own working set,
    shifted each step); ``frozen`` (``mpc.sensitivities: frozen``, its own linearisation);
    ``c`` and ``c_warm`` (the C library, when it builds, cold and warm-started)."""

    def __init__(self, parts, with_c: bool = True):
        from ..nmpc import daqp_qp

        self.py = parts.controller
        self.orig = self.py.control
        self.variants = ["legacy", "default"]
        self.warm_qp = None
        if self.py.dqp is not None:
            self.warm_qp = daqp_qp.DenseQP(self.py.nzv, self.py.ncv, self.py.dqp.fn, warm=True)
            self.variants.append("warm")
        self.frozen_lin = self._frozen_lin(parts)
        self.variants.append("frozen")
        self.c = None
        if with_c:
            try:
                from ..nmpc.c_backend import c_parts
                from ..nmpc.export import EXPORT_FLAGS
                from ..ocp.jit import jit_flags

                self.c, _, self.build = c_parts(self.py, parts.ekf, jit_flags(EXPORT_FLAGS))
                self.c._started = True
                self.c_warm, _, _ = c_parts(self.py, parts.ekf, jit_flags(EXPORT_FLAGS))   # its own context
                self.c_warm._started = True
                self.c_warm.c.lib.cmpc_set_qp_warm_start(self.c_warm.c.ctx, 1)
                self.variants += ["c", "c_warm"]
            except (RuntimeError, OSError) as exc:
                self.build = {"c_library": f"skipped: {str(exc).splitlines()[0][:120]}"}
        self.times = {v: [] for v in self.variants}
        self.cpu = {v: [] for v in self.variants}
        self.du = {v: [] for v in self.variants}
        self.py.control = self
        self.k = 0

    @staticmethod
    def _frozen_lin(parts):
        from dataclasses import replace

        from ..nmpc.prediction import _stage_lin

        pm = parts.pm
        frozen = replace(pm, settings=replace(pm.settings, sensitivities="frozen"))
        return _stage_lin(frozen).map(parts.controller.N)

    def _run(self, v, plan, args):
        py = self.py
        t0 = time.perf_counter()
        if v in ("c", "c_warm"):
            c = self.c if v == "c" else self.c_warm
            c._X[:], c._U[:], c.u_prev = plan
            if self.k:
                c.c.lib.cmpc_qp_shift(c.c.ctx)
            c.lo[:], c.hi[:] = py.lo, py.hi
            c.omega_max[:], c.health[:] = py.omega_max, py.health
            t0, c0 = time.perf_counter(), time.thread_time()
            u, _ = c.control(*args)
            return u, (time.perf_counter() - t0, time.thread_time() - c0)
        py.X[:], py.U[:], py.u_prev = plan[0].copy(), plan[1].copy(), plan[2].copy()
        saved = (py.dqp, py._lin_eval, py.lin, py._lin_buf if hasattr(py, "_lin_buf") else None)
        if v == "legacy":
            py.dqp, py._lin_eval = None, None
        elif v == "warm":
            if self.k:
                self.warm_qp.shift(py._var_perm, py._row_perm)
            py.dqp = self.warm_qp
        elif v == "frozen":
            py.lin, py._lin_eval = self.frozen_lin, None
        try:
            t0, c0 = time.perf_counter(), time.thread_time()
            u, info = self.orig(*args)
            dt = (time.perf_counter() - t0, time.thread_time() - c0)
        finally:
            py.dqp, py._lin_eval, py.lin = saved[0], saved[1], saved[2]
        return (u, info), dt

    def __call__(self, x_hat, P, Xref, Uref=None):
        py = self.py
        plan = (py.X.copy(), py.U.copy(), py.u_prev.copy())
        order = self.variants[self.k % len(self.variants):] + self.variants[:self.k % len(self.variants)]
        results, applied = {}, None
        for v in order:
            out, (dt, cpu) = self._run(v, plan, (x_hat, P, Xref, Uref))
            self.times[v].append(dt)
            self.cpu[v].append(cpu)
            results[v] = out if v.startswith("c") else out[0]
            if v == "default":
                applied = (out, (py.X.copy(), py.U.copy(), py.u_prev.copy()))
        (u, info), after = applied
        py.X[:], py.U[:], py.u_prev = after
        for v, uv in results.items():
            if u is not None and uv is not None:
                self.du[v].append(float(np.max(np.abs(uv - u))))
        self.k += 1
        return u, info


def bench_mpc_step_variants(duration_s: float = 30.0, with_c: bool = True) -> dict:
    """The NMPC step's variants on the same loop, step by step (:class:`_StepVariants`):
    medians, per-step ratios to ``default`` and the largest control difference from it.
    One command: ``python -m cyclo_ocp.bench mpc_step_variants``."""
    import os

    from ..nmpc import scenario
    from .interleave import spread

    parts = _parts(duration_s)
    shadow = _StepVariants(parts, with_c)
    load0 = os.getloadavg()
    scenario.run_parts(parts)
    out = {"case": "mpc_station_keeping_N20_dt0.25_variants", "variants": ",".join(shadow.variants),
           "load_1min_before": load0[0], "load_1min_after": os.getloadavg()[0], **shadow.build}
    # wall time, and the thread's CPU time (on a shared machine the wall time includes the
    # waits for a core; the CPU time is what the step costs)
    ms = {v: np.asarray(t[1:]) * 1e3 for v, t in shadow.times.items()}
    cpu = {v: np.asarray(t[1:]) * 1e3 for v, t in shadow.cpu.items()}
    for v, t in ms.items():
        out[f"{v}_step_median_ms"] = float(np.median(t))
        out[f"{v}_step_p95_ms"] = float(np.percentile(t, 95))
        out[f"{v}_step_cpu_median_ms"] = float(np.median(cpu[v]))
        out[f"{v}_max_control_difference"] = float(max(shadow.du[v])) if shadow.du[v] else float("nan")
        if v != "default":
            out.update(spread(t / ms["default"], f"{v}_over_default"))
            out[f"{v}_over_default_cpu_median"] = float(np.median(cpu[v] / cpu["default"]))
    for key in [k for k in out if k.endswith("_all")]:
        del out[key]                      # the per-step lists: long; the quartiles say enough
    out["target_python_median_ms"], out["target_c_median_ms"], out["target_c_over_python"] = 5.0, 1.0, 0.3
    return out


def bench_cases() -> dict:
    return {"mpc_station_keeping": bench_mpc_station_keeping, "mpc_step_variants": bench_mpc_step_variants}
