"""The NMPC as a C library (issue 22): export, build with cc, the same closed loop on both backends."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "station_keeping_sp.yaml"   # shipped; the fin vehicle compiles in seconds

pytestmark = pytest.mark.skipif(shutil.which("cc") is None, reason="needs the system C compiler")


def _fly(backend: str, duration_s: float = 3.0):
    from cyclo_ocp.nmpc import scenario
    from cyclo_ocp.spec.loading import load_problem

    problem = load_problem(PROBLEM, [f"mpc.duration_s={duration_s}", "mpc.settling_s=0", f"mpc.backend={backend}"])
    parts = scenario.build_loop(problem, str(PROBLEM))
    return parts, scenario.run_parts(parts)


def test_c_backend_flies_the_python_loop_to_1e8():
    """Export, compile (cc), fly 3 s of the shipped problem on both backends: same controls."""
    _, py = _fly("python")
    parts, c = _fly("c")
    assert parts.info["backend"] == "c" and type(parts.controller).__name__ == "CNMPC"
    assert py.solver_failures == 0 and c.solver_failures == 0
    assert len(c.uc) == len(py.uc) == 12
    # the controls move (a loop that applied zeros everywhere would match trivially)
    assert np.max(np.abs(py.uc)) > 1.0
    assert np.max(np.abs(c.uc - py.uc)) < 1e-8
    assert np.max(np.abs(c.x_hat - py.x_hat)) < 1e-8        # the EKF in C too
    # DAQP's allocations stayed inside the arena sized at export
    from cyclo_ocp.nmpc.export import arena_bytes

    ctl = parts.controller
    assert 0 < ctl.c.lib.cmpc_arena_high_water() <= arena_bytes(ctl.nzv, ctl.ncv)


def test_export_command_writes_sources_and_refuses_converged_mode(tmp_path, capsys):
    from cyclo_ocp.mpc import entry

    out = tmp_path / "lib"
    assert entry(["export", str(PROBLEM), "--out", str(tmp_path / "bad"), "--set", "mpc.mode=converged"]) == 2
    assert "mpc.mode" in capsys.readouterr().err
    assert not (tmp_path / "bad").exists()
    assert entry(["export", str(PROBLEM), "--out", str(out)]) == 0
    for name in ("cmpc.h", "cmpc.c", "cmpc_config.h", "cmpc_gen_rti.c", "Makefile", "CMakeLists.txt",
                 "daqp/LICENSE", "export.json"):
        assert (out / name).is_file(), name
    header = (out / "cmpc.h").read_text()
    assert "cmpc_step" in header and "cmpc_init" in header


def _random_qp(rng, n=24, na=30):
    Q = rng.standard_normal((n, n))
    H = Q @ Q.T + n * np.eye(n)
    A = rng.standard_normal((na, n))
    g = 10.0 * rng.standard_normal(n)
    return H, g, A, -np.ones(na), np.ones(na), -0.5 * np.ones(n), 0.5 * np.ones(n)


def test_direct_daqp_is_casadis_daqp_and_a_warm_start_keeps_the_minimiser():
    """DenseQP (DAQP 0.5.0 through cmpc_qp.c) against CasADi's conic('daqp') on the same QP;
    a warm start from the last working set: the same minimiser in fewer iterations."""
    import casadi as ca

    from cyclo_ocp.nmpc import daqp_qp

    fn = daqp_qp.load()
    if fn is None:
        pytest.skip("DAQP could not be built")
    rng = np.random.default_rng(3)
    H, g, A, lba, uba, lbx, ubx = _random_qp(rng)
    n, na = A.shape[1], A.shape[0]
    conic = ca.conic("q", "daqp", {"h": ca.Sparsity.dense(n, n), "a": ca.Sparsity.dense(na, n)},
                     {"error_on_fail": False})
    ref = np.array(conic(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)["x"]).ravel()
    qp = daqp_qp.DenseQP(n, na, fn, warm=True)
    ok, z, status = qp.solve(H, g, A, lba, uba, lbx, ubx)
    assert ok and status == "EXIT_OPTIMAL"
    assert np.max(np.abs(z - ref)) < 1e-12
    cold_iter = qp.iterations
    n_active = int(np.sum(qp.sense & daqp_qp.SENSE_ACTIVE))
    assert n_active >= 5          # the bounds bind: a warm start has something to keep
    # the next "sample": the same QP moved a little; warm from the working set against cold
    g2 = g + 0.01 * rng.standard_normal(n)
    ok, z_warm, _ = qp.solve(H, g2, A, lba, uba, lbx, ubx)
    warm_iter = qp.iterations
    cold = daqp_qp.DenseQP(n, na, fn, warm=False)
    ok2, z_cold, _ = cold.solve(H, g2, A, lba, uba, lbx, ubx)
    assert ok and ok2
    assert np.max(np.abs(z_warm - z_cold)) < 1e-9
    assert warm_iter < cold.iterations and cold.iterations >= cold_iter // 2


def test_warm_started_loop_flies_the_cold_loop():
    """mpc.qp_warm_start on the shipped problem, Python backend: the controls of the cold
    loop to 1e-6 (the QP's minimiser is unique), fewer DAQP iterations in all."""
    from cyclo_ocp.nmpc import scenario
    from cyclo_ocp.spec.loading import load_problem

    runs = {}
    for warm in (False, True):
        problem = load_problem(PROBLEM, ["mpc.duration_s=2.0", "mpc.settling_s=0", f"mpc.qp_warm_start={warm}"])
        parts = scenario.build_loop(problem, str(PROBLEM))
        ctl = parts.controller
        if ctl.dqp is None:
            pytest.skip("DAQP could not be built")
        iters, control = [], ctl.control

        def counted(*a, control=control, ctl=ctl, iters=iters):
            out = control(*a)
            iters.append(ctl.dqp.iterations)
            return out
        ctl.control = counted
        runs[warm] = (scenario.run_parts(parts), sum(iters))
    (cold, it_cold), (warm, it_warm) = runs[False], runs[True]
    assert cold.solver_failures == warm.solver_failures == 0
    assert np.max(np.abs(cold.uc)) > 1.0
    assert np.max(np.abs(warm.uc - cold.uc)) < 1e-6
    assert it_warm < it_cold


def test_warm_start_needs_daqp(tmp_path, capsys):
    from cyclo_ocp.mpc import entry

    code = entry([str(PROBLEM), "--out", str(tmp_path / "out"), "--set", "mpc.qp_warm_start=true",
                 "--set", "mpc.qp_solver=osqp", "--set", "mpc.duration_s=0.5", "--set", "mpc.settling_s=0"])
    err = capsys.readouterr().err
    assert code == 2 and "mpc.qp_warm_start" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()
