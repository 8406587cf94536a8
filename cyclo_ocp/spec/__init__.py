"""Problem files: the schema, loading, preparing a run, the vehicle OCP, solve-and-verify.

Typical use::

    from cyclo_ocp.spec import load_problem, solve_problem
    problem = load_problem("problems/heave.yaml")
    result = solve_problem(problem)
    print(result.status, result.final_time_s)

The names below are loaded on first use, so that reading and checking a problem file
(what a command does before anything else) does not pay for CasADi and the models.
"""

from importlib import import_module

_EXPORTS = {
    "ProblemError": "errors",
    "load_problem": "loading", "apply_sets": "loading", "read_yaml_mapping": "loading",
    "validate_problem": "loading",
    "Problem": "schema",
    "Prepared": "prepare", "SimulationResult": "prepare", "edge_controls": "prepare", "fly": "prepare",
    "prepare": "prepare", "simulate_problem": "prepare",
    "SolveResult": "solve", "solve_problem": "solve", "verify": "solve",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
