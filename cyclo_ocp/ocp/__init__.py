"""Generic direct-collocation layer: OCP description, transcription, mesh refinement.

Typical use::

    from cyclo_ocp.ocp import OCP, Objective, DirectCollocation
    ocp = OCP(f, nx, nu, objective=Objective.min_time(), tf=(1.0, 100.0), ...)
    sol = DirectCollocation(intervals=60, scheme="radau", degree=3).solve(ocp, guess)
"""

from .collocation import CollocationScheme, make_scheme, uniform_mesh
from .problem import (OCP, ActuatorMap, Constraint, Objective, Scaling, corridor_constraint, ellipse_keep_out,
                      terminal_state_constraint, with_actuator_states)
from .refine import RefinementResult, solve_with_refinement
from .solution import Solution, TrajectoryGuess
from .transcription import CollocationNLP, DirectCollocation

__all__ = [
    "OCP", "Objective", "Constraint", "Scaling", "ActuatorMap", "with_actuator_states",
    "terminal_state_constraint", "corridor_constraint", "ellipse_keep_out",
    "CollocationScheme", "make_scheme", "uniform_mesh",
    "DirectCollocation", "CollocationNLP", "Solution", "TrajectoryGuess",
    "solve_with_refinement", "RefinementResult",
]
