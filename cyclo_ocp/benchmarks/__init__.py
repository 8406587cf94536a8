"""Benchmark cases behind ``python -m cyclo_ocp.bench`` (run on demand, never by the tests)."""

from __future__ import annotations


def all_cases() -> dict:
    """Every case by name: model and simulator, then the OCPs (with the rockit peer)."""
    from . import model_cases, ocp_cases

    cases = dict(model_cases.bench_cases())
    for name, fn in ocp_cases.bench_cases().items():
        cases.setdefault(name, fn)
    return cases
