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
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
PROBLEM = ROOT / "problems" / "station_keeping.yaml"


def _ours(duration_s: float, sets=()):
    from ..nmpc import loop, scenario
    from ..spec.loading import load_problem

    problem = load_problem(PROBLEM, [f"mpc.duration_s={duration_s}", "mpc.settling_s=0", *sets])
    parts = scenario.build_loop(problem, str(PROBLEM))
    res = scenario.run_parts(parts)
    st = res.solve_s[1:] * 1e3          # the first step carries one-off warm-up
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
    xk = parts.x0.copy()
    mpc.x0 = xk
    mpc.set_initial_guess()
    times, statuses = [], []
    for k in range(steps):
        t1 = time.perf_counter()
        uk = np.asarray(mpc.make_step(xk.reshape(-1, 1))).ravel()
        times.append(time.perf_counter() - t1)
        statuses.append(str(mpc.solver_stats.get("return_status", "")))
        xk = np.array(pm.step(xk, uk, np.concatenate([parts.problem.environment.current_m_s, np.zeros(3),
                                                       np.ones(pm.n_cp)]))).ravel()
    ts = np.array(times) * 1e3
    return {"do_mpc_version": do_mpc.__version__, "do_mpc_setup_s": setup_s, "do_mpc_steps": steps,
            "do_mpc_step_median_ms": float(np.median(ts)), "do_mpc_step_max_ms": float(np.max(ts)),
            "do_mpc_median_after_first_ms": float(np.median(ts[1:])) if ts.size > 1 else float("nan"),
            "do_mpc_step_times_ms": " ".join(f"{v:.0f}" for v in ts),
            "do_mpc_statuses": ",".join(sorted(set(statuses)))}


def bench_mpc_station_keeping(duration_s: float = 30.0, peer_steps: int = 10) -> dict:
    parts, _, out = _ours(duration_s)
    out["case"] = "mpc_station_keeping_N20_dt0.25"
    _, _, frozen = _ours(duration_s, ["mpc.sensitivities=frozen"])
    out.update({"frozen_" + k: v for k, v in frozen.items() if k.startswith("nmpc_step")})
    peer = _do_mpc(parts, peer_steps)
    out.update(peer)
    if "do_mpc_step_median_ms" in peer:
        out["speedup_over_do_mpc"] = peer["do_mpc_step_median_ms"] / out["nmpc_step_median_ms"]
        out["speedup_over_do_mpc_after_first"] = peer["do_mpc_median_after_first_ms"] / out["nmpc_step_median_ms"]
        out["target_speedup"] = 500.0
    return out


def bench_cases() -> dict:
    return {"mpc_station_keeping": bench_mpc_station_keeping}
