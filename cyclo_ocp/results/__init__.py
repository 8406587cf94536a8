"""What a run leaves behind: the output folder, summary.json, trajectory.csv and plots.

Status vocabulary (``summary.json`` ``status``, the same for every command):

``optimal``
    an OCP solved to IPOPT's tolerance whose re-simulation verified;
``done``
    a simulation, replay, MPC run or design that ran to the end;
``not_verified``
    solved, but the re-simulation left the verification tolerances;
``infeasible``
    the solver proved (locally) that no point satisfies the constraints, or a trim
    that no setting can hold;
``failed``
    anything else that did not finish (solver gave up, integrator failed, diverged).

The solver's or integrator's own words go in ``message``.
"""

from .output_dir import OutputDir, OutputDirError
from .summary import STATUSES, base_summary, status_of_solve

__all__ = ["OutputDir", "OutputDirError", "STATUSES", "base_summary", "status_of_solve"]
