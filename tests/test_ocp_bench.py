"""The OCP benchmark module is wired up (the benchmark itself only runs on demand)."""

import numpy as np

from cyclo_ocp.benchmarks import ocp_cases as ocp_bench


def test_bench_cases_are_callables_for_every_problem_and_size():
    cases = ocp_bench.bench_cases()
    for p in ocp_bench.PROBLEMS:
        for n in ocp_bench.SIZES:
            assert callable(cases[f"ocp_{p}_N{n}"])
    assert callable(cases["ocp_surrogate_share"])


def test_tiny_case_runs_and_reports_fields():
    problem, prep, ocp, guess = ocp_bench.problem_setup("heave_sp")
    r = ocp_bench.solve_ours(ocp, guess, problem, 4, jit=False)
    for key in ("ours_iterations", "ours_solve_s", "ours_per_iter_ms", "ours_fn_s", "ours_rest_s", "ours_build_s"):
        assert np.isfinite(r[key])
    assert r["ours_fn_s"] <= r["ours_solve_s"]
