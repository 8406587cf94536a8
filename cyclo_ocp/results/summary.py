"""The fields every ``summary.json`` starts with, and the one status vocabulary."""

from __future__ import annotations

import time

from .. import __version__

STATUSES = ("optimal", "done", "not_verified", "infeasible", "failed")

# IPOPT return statuses that mean "no feasible point" rather than "gave up"
_INFEASIBLE = {"Infeasible_Problem_Detected", "Local_Infeasibility"}


def base_summary(command: str, problem_path, status: str, started: float, message: str = "") -> dict:
    if status not in STATUSES:
        raise ValueError(f"unknown status {status!r}")
    return {"status": status, "message": message, "command": command,
            "problem": str(problem_path) if problem_path else None,
            "version": __version__, "wall_time_s": time.perf_counter() - started}


def status_of_solve(success: bool, solver_status: str, verified: bool) -> str:
    """The summary status of an OCP solve from IPOPT's return status and the verification."""
    if success:
        return "optimal" if verified else "not_verified"
    return "infeasible" if solver_status in _INFEASIBLE else "failed"
