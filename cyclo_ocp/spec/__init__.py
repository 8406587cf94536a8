"""Problem files: the schema, loading, preparing a run, the vehicle OCP, solve-and-verify.

Typical use::

    from cyclo_ocp.spec import load_problem, solve_problem
    problem = load_problem("problems/heave.yaml")
    result = solve_problem(problem)
    print(result.status, result.final_time_s)
"""

from .errors import ProblemError
from .loading import apply_sets, load_problem, read_yaml_mapping, validate_problem
from .prepare import Prepared, SimulationResult, edge_controls, fly, prepare, simulate_problem
from .schema import Problem
from .solve import SolveResult, solve_problem, verify

__all__ = ["ProblemError", "load_problem", "apply_sets", "read_yaml_mapping", "validate_problem", "Problem",
           "Prepared", "prepare", "fly", "simulate_problem", "SimulationResult", "edge_controls",
           "solve_problem", "SolveResult", "verify"]
