"""Benchmark cases behind ``python -m cyclo_ocp.bench`` (run on demand, never by the tests)."""

from __future__ import annotations


def all_cases() -> dict:
    """Every case by name: model and simulator, the OCPs (with the rockit peer), the MPC (with do-mpc)."""
    from . import model_cases, mpc_cases, ocp_cases

    cases = dict(model_cases.bench_cases())
    for name, fn in ocp_cases.bench_cases().items():
        cases.setdefault(name, fn)
    for name, fn in mpc_cases.bench_cases().items():
        cases.setdefault(name, fn)
    return cases
