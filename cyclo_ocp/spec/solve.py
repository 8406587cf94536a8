"""Solving a problem's ``ocp`` section with verification: the library behind ``solve``.

Transcribes by direct collocation, solves with IPOPT, re-simulates the optimal
controls with CVODES from the initial state, and refines the mesh until the
re-simulated track stays within the verification tolerances of the collocated one.
Nothing is reported as optimal that did not verify.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..ocp.refine import simulate_solution, solve_with_refinement
from ..ocp.solution import Solution, TrajectoryGuess
from ..ocp.transcription import DirectCollocation
from ..results.summary import status_of_solve
from ..sim.integrate import Trajectory, _finish, simulate, simulate_cvodes
from .errors import ProblemError
from .prepare import Prepared, energy_estimate_j, prepare
from .schema import Problem
from .vehicle_ocp import OCPSpecError, build_vehicle_ocp, terminal_violation


@dataclass
class SolveResult:
    """The outcome of :func:`solve_problem`.

    Attributes
    ----------
    status : str
        ``optimal`` (solved and verified), ``not_verified``, ``infeasible`` or ``failed``.
    message : str
        IPOPT's return status, and the verification's complaint if any.
    solution : Solution
        The last collocation solution (states, controls, multipliers).
    verification : dict
        ``passed``, ``max_position_error_m``, ``max_attitude_error_deg``,
        ``terminal_violation`` (in units of the tolerances) and ``message``.
    trajectory : Trajectory or None
        The CVODES re-simulation of the optimal controls (None if never solved).
    rounds : list of dict
        One entry per mesh-refinement round.
    prepared : Prepared
        The vehicle model, initial state and schedule the problem was built from.
    reference_check : dict or None
        The optimum's controls re-flown on the reference CP map (:func:`reference_check`).
    """

    status: str
    message: str
    solution: Solution
    verification: dict
    trajectory: Trajectory | None
    rounds: list = field(default_factory=list)
    prepared: Prepared | None = None
    reference_check: dict | None = None

    @property
    def ok(self) -> bool:
        return self.status == "optimal"

    @property
    def final_time_s(self) -> float:
        return float(self.solution.tf)

    @property
    def iterations(self) -> int:
        """IPOPT iterations of every round, the coarse-mesh start included."""
        return int(sum(r["iterations"] + (r.get("coarse_iterations") or 0) for r in self.rounds))

    @property
    def solve_time_s(self) -> float:
        return float(sum(r["solve_time_s"] for r in self.rounds))


def final_time_guess(problem: Problem) -> float:
    """The given tf (guess), else the simulation duration kept inside the tf bounds (s)."""
    spec = problem.ocp
    if spec.final_time_s or spec.final_time_guess_s:  # a given guess is checked against the bounds by the schema
        return float(spec.final_time_s or spec.final_time_guess_s)
    derived = problem.simulation.duration_s if problem.simulation else np.mean(spec.final_time_bounds_s)
    return float(np.clip(derived, *spec.final_time_bounds_s))


def initial_guess(problem: Problem, prep: Prepared, tf_guess: float):
    """A previous solution, a forward simulation of the problem's own schedule, or a line."""
    spec = problem.ocp
    if spec.guess_file:
        try:
            return Solution.load(spec.guess_file)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ProblemError(spec.guess_file, "ocp.guess_file", f"cannot read a solution: {exc}") from None
    if spec.guess == "simulate":
        tr = simulate(prep.model, prep.x0, prep.schedule.sample, tf_guess, tf_guess / 400, "rk4",
                      problem.environment.current_m_s, problem.controls.interpolation)
        if tr.ok:
            return TrajectoryGuess(tr.t, tr.x, tr.u, tf_guess)
    return TrajectoryGuess.linear(prep.x0, prep.x0, tf_guess, prep.u0)


def guess_energy_j(problem: Problem, prep: Prepared, guess) -> float | None:
    """Shaft energy of a sampled guess (sets the energy objective's scale)."""
    if isinstance(guess, TrajectoryGuess) and guess.u is not None:
        return energy_estimate_j(prep.model, guess.t, guess.x, guess.u, problem.environment.current_m_s)
    return None


def build_ocp(problem: Problem, prep: Prepared, where: str):
    """The problem's OCP and its (actuator-augmented) initial guess."""
    tf_guess = final_time_guess(problem)
    guess = initial_guess(problem, prep, tf_guess)
    try:
        ocp = build_vehicle_ocp(prep.model, problem.ocp, prep.x0, problem.environment.current_m_s, tf_guess,
                                guess_energy_j(problem, prep, guess), prep.u0)
    except OCPSpecError as exc:
        raise ProblemError(where, exc.key, str(exc)) from None
    if isinstance(guess, Solution):
        check_guess_layout(guess, ocp, where, problem.ocp.guess_file)
    return ocp, augment_guess(guess, ocp.actuators)


def check_guess_layout(guess: Solution, ocp, where: str, path: str) -> None:
    """Refuse a warm start whose states and controls are not this OCP's (another vehicle's)."""
    if guess.nx == ocp.nx and guess.nu == ocp.nu:
        return
    names = ", ".join(guess.control_names) or f"{guess.nu} controls"
    raise ProblemError(where, "ocp.guess_file", f"{path} has {guess.nx} states and controls {names}; this "
                       f"problem has {ocp.nx} states and {', '.join(ocp.control_names)} (another vehicle's "
                       f"or another rate-limit setting's solution?)")


def method_for(problem: Problem, progress=None) -> DirectCollocation:
    m = problem.ocp.mesh
    return DirectCollocation(intervals=m.intervals, scheme=m.scheme, degree=m.degree, controls=m.controls,
                             coarse_intervals=m.coarse_intervals, coarse_tol=m.coarse_tol, threads=m.threads,
                             coarse_ipopt_options=dict(m.coarse_ipopt) or None, coarse_duals=m.coarse_duals,
                             tf_layout=m.tf_layout, state_bounds=m.state_bounds, expand=m.expand, derivatives=m.derivatives,
                             jit=m.jit, quiet=True, progress=progress, ipopt_options=dict(problem.ocp.ipopt) or None,
                             accept_acceptable=problem.ocp.accept_acceptable,
                             solver=problem.ocp.solver, solver_options=dict(problem.ocp.fatrop) or None)


def vehicle_controls(sol: Solution, amap, t) -> np.ndarray:
    """The vehicle's controls (n, nu) at times t: direct, or from actuator states and rates."""
    t = np.atleast_1d(t)
    v = np.atleast_2d(sol.control_at(t))
    if amap is None:
        return v
    return amap.original_control(np.atleast_2d(sol.state_at(t)), v)


def augment_guess(guess, amap):
    """A vehicle-space guess (x, u) as a guess of the actuator-augmented problem."""
    if amap is None or not isinstance(guess, TrajectoryGuess) or guess.u is None:
        return guess
    t, x, u = np.asarray(guess.t), np.asarray(guess.x), np.asarray(guess.u)
    ua = u[:, amap.actuated]
    rates = np.gradient(ua, t, axis=0) if len(t) > 1 else np.zeros_like(ua)
    return TrajectoryGuess(t, np.hstack([x, ua]), np.hstack([u[:, amap.free], rates]), guess.tf)


def verify(sol: Solution, prep: Prepared, problem: Problem, amap=None, ocp=None) -> tuple[dict, Trajectory]:
    """Re-simulate the optimal controls with CVODES and compare with the collocation.

    Piecewise-constant controls are held over each interval; rate-limited controls are
    actuator states, linear within an interval, so they are ramped between samples (mesh
    points included: exact). Continuous control polynomials (with ``ocp``, the problem
    that produced ``sol``) are integrated as the polynomials themselves, so the plant gets
    exactly the optimal controls.
    """
    spec = problem.ocp
    ctrl = lambda t: vehicle_controls(sol, amap, t).T  # noqa: E731
    n = max(200, 8 * sol.n_intervals)
    held = sol.controls == "constant" and amap is None
    if sol.controls == "continuous" and amap is None and ocp is not None:
        try:
            rs = simulate_solution(sol, ocp, points_per_interval=-(-n // sol.n_intervals), x0=prep.x0)
            bad = "" if np.all(np.isfinite(rs.x)) else "state diverged"
            tr = _finish(prep.model, rs.t, rs.x, rs.u, problem.environment.current_m_s, "failed" if bad else "done",
                         bad, {"integrator": "cvodes", "controls": "polynomial"})
        except RuntimeError as exc:
            tr = _finish(prep.model, np.zeros(1), prep.x0[None, :], ctrl(np.zeros(1)).T,
                         problem.environment.current_m_s, "failed", f"CVODES failed: {str(exc).splitlines()[0][:120]}")
    else:
        tr = simulate_cvodes(prep.model, prep.x0, ctrl, sol.tf, sol.tf / n, problem.environment.current_m_s,
                             "constant" if held else "linear", 1e-10, 1e-12, breakpoints=sol.t_mesh)
    ver = spec.verification
    if not tr.ok:
        return {"passed": False, "message": tr.message, "max_position_error_m": None,
                "max_attitude_error_deg": None, "terminal_violation": None}, tr
    xc = sol.state_at(tr.t)
    pos = float(np.max(np.linalg.norm(tr.x[:, :3] - xc[:, :3], axis=1)))
    att = float(np.degrees(np.max(np.abs(np.angle(np.exp(1j * (tr.x[:, 3:6] - xc[:, 3:6])))))))
    term = terminal_violation(spec, tr.x[-1], ver)
    passed = pos <= ver.position_tol_m and att <= ver.attitude_tol_deg and term <= 1.0
    msg = "" if passed else (f"re-simulation left the tolerances: position {pos:.3g} m, attitude {att:.3g} deg, "
                             f"terminal {term:.3g} x tol")
    return {"passed": bool(passed), "max_position_error_m": pos, "max_attitude_error_deg": att,
            "terminal_violation": term, "message": msg}, tr


def reference_check(sol: Solution, prep: Prepared, problem: Problem, tr: Trajectory | None, amap=None) -> dict:
    """The optimum's controls re-flown on the reference CP map, against the verified re-simulation ``tr``.

    Controls as in :func:`verify`: held or ramped between samples; continuous control
    polynomials are sampled on the re-simulation's grid and ramped between the samples.
    """
    from .reference_check import not_applicable, reflight

    rc = problem.ocp.reference_check
    if not rc.enabled:
        return not_applicable("switched off (ocp.reference_check.enabled: false)")
    held = sol.controls == "constant" and amap is None
    ctrl = lambda t: vehicle_controls(sol, amap, t).T  # noqa: E731
    pos_tol = rc.position_tol_m or problem.ocp.verification.position_tol_m
    return reflight(prep.model, prep.x0, ctrl, tr, problem.environment.current_m_s,
                    "constant" if held else "linear", sol.t_mesh, rc.energy_tol_pct, pos_tol)



def print_iteration(it: int, obj: float, inf: float) -> None:
    """IPOPT progress of a solve, every tenth iteration (the solve command's verbose output)."""
    if it % 10 == 0:
        print(f"  iter {it:4d}  objective {obj: .6e}  infeasibility {inf:.2e}", flush=True)

def solve_problem(problem: Problem, where: str = "", quiet: bool = True) -> SolveResult:
    """Solve, verify and refine the problem's ``ocp`` section.

    Parameters
    ----------
    problem : Problem
        A validated problem (see :func:`cyclo_ocp.spec.load_problem`) with an ``ocp`` section.
    where : str
        Where the problem came from (file name), for error messages.
    quiet : bool
        No progress output.

    Returns
    -------
    SolveResult
    """
    if problem.ocp is None:
        raise ProblemError(where, "ocp", "the problem has no 'ocp' section")
    spec = problem.ocp
    prep = prepare(problem, where)
    ocp, guess = build_ocp(problem, prep, where)
    amap = ocp.actuators

    def report(entry):
        print(f"round {entry['round']}: N={entry['intervals']} {entry['status']} in {entry['iterations']} it, "
              f"{entry['solve_time_s']:.2f} s; tf {entry['tf']:.3f} s; verification "
              f"{'passed' if entry.get('passed') else 'failed'}", flush=True)

    trajectories = {}

    def accept(sol):
        ver, tr = verify(sol, prep, problem, amap, ocp)
        trajectories["last"] = tr
        return ver

    ver_s = spec.verification
    scale = np.array([ver_s.position_tol_m] * 3 + [np.radians(ver_s.attitude_tol_deg)] * 3 + [1e3] * (ocp.nx - 6))
    res = solve_with_refinement(ocp, method_for(problem, None if quiet else print_iteration), guess, tol=0.2,
                                max_rounds=ver_s.max_refinements + 1, max_intervals=ver_s.max_intervals,
                                scale=scale, accept=accept, on_round=None if quiet else report)
    sol = res.solution
    ver = res.accepted or {"passed": False, "message": "not solved"}
    tr = trajectories.get("last") if sol.success else None
    status = status_of_solve(sol.success, sol.status, bool(ver.get("passed")))
    message = sol.status + (f"; {ver['message']}" if ver.get("message") else "")
    rounds = [{k: e.get(k) for k in ("round", "intervals", "status", "iterations", "solve_time_s", "build_time_s",
                                     "jit_compile_s", "coarse_iterations", "objective",
                                     "tf", "passed", "max_position_error_m", "max_attitude_error_deg",
                                     "terminal_violation")} for e in res.history]
    for r in rounds:
        r["final_time_s"] = r.pop("tf")
    refc = reference_check(sol, prep, problem, tr, amap) if tr is not None else None
    return SolveResult(status, message, sol, ver, tr, rounds, prep, refc)
