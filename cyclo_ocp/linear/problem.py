"""From a problem file's ``linear`` section to a trim, a linear model, an analysis and a controller.

    from cyclo_ocp.spec.loading import load_problem
    from cyclo_ocp.linear.problem import analyse, controller_from_problem
    problem = load_problem("problems/hover_lqr.yaml")
    ctrl = controller_from_problem(problem)          # discrete LQI + allocation
    u = ctrl.control(0.0, x_hat, ctrl.reference(position=(0, 0, 5), heading=0.0))
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..names import STATE_INDEX, STATE_KEYS, STATES
from ..sim.integrate import Trajectory, simulate
from ..spec.errors import ProblemError
from ..spec.prepare import load_model
from ..spec.schema import Problem
from ..units import DEG, RPM
from ..vehicle.model import VehicleModel
from . import modal, reach
from .allocation import build_allocator
from .closed_loop import closed_loop_model, fly_sampled, recovery_errors
from .controller import LQRController
from .linearize import effectiveness, finite_difference_error, linearize
from .lqr import LQRDesign, design_lqr, state_indices
from .trim import TrimCondition, TrimPoint, solve_trim

# Bryson defaults: acceptable deviations in edge units, by the key's kind
STATE_DEV_DEFAULT = {"m": 0.5, "deg": 10.0, "m_s": 0.25, "deg_s": 5.0}
PLANE_DEV_DEG, SPEED_DEV_RPM, PHASE_DEV_DEG = 10.0, 60.0, 45.0


def _key_kind(key: str) -> str:
    for suffix in ("deg_s", "m_s", "deg", "m"):
        if key.endswith("_" + suffix):
            return suffix
    raise KeyError(key)


def state_deviations(problem: Problem) -> np.ndarray:
    """Acceptable deviation of each of the 12 states (SI), the problem's or the defaults."""
    given = problem.linear.max_state_deviation
    return np.array([given.get(s.key, STATE_DEV_DEFAULT[_key_kind(s.key)]) * s.to_si for s in STATES])


def input_deviations(problem: Problem, model: VehicleModel, where: str) -> np.ndarray:
    """Acceptable deviation of each channel (SI), the problem's or the defaults."""
    given = problem.linear.max_control_deviation
    for key in given:
        _check_channel(model, key, where, f"linear.max_control_deviation.{key}")
    out = []
    for c in model.channels:
        if c.key in given:
            out.append(given[c.key] * c.to_si)
        elif c.name.endswith("_phase"):
            out.append(PHASE_DEV_DEG * DEG)
        elif c.unit == "rad_s":
            out.append(SPEED_DEV_RPM * RPM)
        else:
            out.append(PLANE_DEV_DEG * DEG)
    return np.array(out)


def _check_channel(model: VehicleModel, key: str, where: str, at: str) -> int:
    try:
        return model.channel_index(key)
    except KeyError:
        known = ", ".join(c.key for c in model.channels)
        raise ProblemError(where, at, f"unknown control '{key}' for {model.name} (known: {known})") from None


def trim_condition(problem: Problem, model: VehicleModel, where: str) -> TrimCondition:
    """The section's steady condition in SI, checked against the vehicle."""
    lin = problem.linear
    issues = []
    fixed = {}
    for key, val in lin.fixed_controls.items():
        try:
            j = _check_channel(model, key, where, f"linear.fixed_controls.{key}")
        except ProblemError as exc:
            issues += exc.issues
            continue
        c = model.channels[j]
        si = val * c.to_si
        if not c.lower - 1e-12 <= si <= c.upper + 1e-12:
            issues.append((where, f"linear.fixed_controls.{key}",
                           f"{val} is outside the vehicle's limits [{c.lower / c.to_si:g}, {c.upper / c.to_si:g}]"))
        fixed[j] = si
    if lin.condition in ("cruise", "turn") and lin.speed_m_s <= 0:
        issues.append((where, "linear.speed_m_s", f"a {lin.condition} needs a positive speed"))
    if lin.condition == "hover" and (lin.speed_m_s != 0 or lin.descent_rate_m_s != 0):
        issues.append((where, "linear.condition", "hover means speed_m_s = descent_rate_m_s = 0"))
    if lin.condition == "descent" and lin.descent_rate_m_s == 0:
        issues.append((where, "linear.descent_rate_m_s", "a descent needs a non-zero descent rate"))
    if lin.condition == "turn" and not lin.turn_radius_m:
        issues.append((where, "linear.turn_radius_m", "a turn needs a non-zero radius"))
    if lin.condition != "turn" and lin.turn_radius_m:
        issues.append((where, "linear.turn_radius_m", "only a turn has a radius"))
    if lin.cp_bias_rpm > 0 and not model.cps:
        issues.append((where, "linear.cp_bias_rpm", f"{model.name} has no CPs"))
    elif model.cps:
        top = model.channels[model.channel_index(f"{model.cps[0].name}_speed")].upper
        if lin.cp_bias_rpm * RPM > top:
            issues.append((where, "linear.cp_bias_rpm", f"above the CPs' speed limit ({top / RPM:g} rpm)"))
    if issues:
        raise ProblemError.of(issues)
    ini = problem.initial
    return TrimCondition(speed=lin.speed_m_s, descent_rate=lin.descent_rate_m_s,
                         turn_radius=lin.turn_radius_m if lin.condition == "turn" else None,
                         position=tuple(ini.position_m), heading=math.radians(ini.euler_deg[2]),
                         fixed=fixed, cp_bias=lin.cp_bias_rpm * RPM, max_tilt=lin.max_tilt_deg * DEG)


def actuator_groups(model: VehicleModel) -> dict[str, list[int]]:
    """Channel indices by kind: planes, screw, CPs."""
    groups = {"planes": [], "screw": [], "cps": []}
    for j, c in enumerate(model.channels):
        key = "cps" if c.name.startswith("cp") else "screw" if c.name == "screw" else "planes"
        groups[key].append(j)
    return {g: cols for g, cols in groups.items() if cols}


def _schedule_guess(problem: Problem, model: VehicleModel) -> np.ndarray:
    """Initial controls from the schedule's t = 0 keyframe (edge units to SI)."""
    u = np.zeros(model.nu)
    if problem.controls.schedule and problem.controls.schedule[0].t_s == 0.0:
        for key, val in problem.controls.schedule[0].values().items():
            try:
                j = model.channel_index(key)
            except KeyError:
                continue
            u[j] = float(val) * model.channels[j].to_si
    return u


@dataclass
class Analysis:
    """Everything ``linearize`` computes about one problem."""

    model: VehicleModel
    condition: TrimCondition
    trim: TrimPoint
    trim_unbiased: TrimPoint | None
    sys: "control.StateSpace | None" = None
    fd_error: dict = field(default_factory=dict)
    modes: list = field(default_factory=list)
    controllability: reach.Reachability | None = None
    observability: reach.Reachability | None = None
    reach_by_group: dict = field(default_factory=dict)
    G: np.ndarray | None = None
    continuous: LQRDesign | None = None
    discrete: LQRDesign | None = None
    state_dev: np.ndarray | None = None
    input_dev: np.ndarray | None = None
    design_error: str = ""


def solve_problem_trim(problem: Problem, where: str = "") -> tuple[VehicleModel, TrimCondition, TrimPoint,
                                                                      TrimPoint | None]:
    """Model, condition and trim of the problem (and the trim without the CP bias, for its cost)."""
    if problem.linear is None:
        raise ProblemError(where, "linear", "the problem has no 'linear' section")
    model = load_model(problem, where)
    cond = trim_condition(problem, model, where)
    cur = problem.environment.current_m_s
    guess = _schedule_guess(problem, model)
    trim = solve_trim(model, cond, guess, cur, problem.linear.trim_tol)
    unbiased = None
    if cond.cp_bias > 0:
        # the trim NLP is not convex: the unbiased optimum is sought from the problem's guess and
        # from the biased trim (which is feasible for it), and the lower power kept
        free = TrimCondition(**{**cond.__dict__, "cp_bias": 0.0})
        starts = [solve_trim(model, free, u0, cur, problem.linear.trim_tol) for u0 in (guess, trim.u)]
        ok = [t for t in starts if t.success] or starts
        unbiased = min(ok, key=lambda t: t.total_power_w)
    return model, cond, trim, unbiased


def design_inputs(model: VehicleModel, cond: TrimCondition, G: np.ndarray) -> list[int]:
    """Channels the controller drives: not held fixed, and with some effect at the trim."""
    return [j for j in range(model.nu) if j not in cond.fixed and np.max(np.abs(G[:, j])) > 1e-9]


def analyse(problem: Problem, where: str = "") -> Analysis:
    """Trim, linearise, analyse and design (continuous LQR and discrete LQR/LQI) for ``problem``.

    The returned analysis has no linear model when the trim failed.
    """
    model, cond, trim, unbiased = solve_problem_trim(problem, where)
    res = Analysis(model, cond, trim, unbiased)
    if not trim.success:
        return res
    lin = problem.linear
    cur = problem.environment.current_m_s
    res.state_dev, res.input_dev = state_deviations(problem), input_deviations(problem, model, where)
    res.sys = linearize(model, trim.x, trim.u, lin.outputs, cur)
    A, B = np.asarray(res.sys.A), np.asarray(res.sys.B)
    res.fd_error = finite_difference_error(model, trim.x, trim.u, cur)
    groups = actuator_groups(model)
    res.modes = modal.modes(A, B, groups, res.state_dev, res.input_dev)
    As, Bs = modal.scaled(A, B, res.state_dev, res.input_dev)
    res.controllability = reach.reachability(As, Bs)
    Cs = np.asarray(res.sys.C) @ np.diag(res.state_dev) / res.state_dev[[STATE_INDEX[k] for k in lin.outputs]][:, None]
    res.observability = reach.reachability(As.T, Cs.T)
    res.reach_by_group = reach.reach_by_group(As, Bs, groups)
    res.G = effectiveness(model, trim.x, trim.u, cur)
    states = state_indices(lin.design_states or list(STATE_KEYS))
    integral = state_indices(lin.integral_states)
    missing = [STATES[k].key for k in integral if k not in states]
    if missing:
        raise ProblemError(where, "linear.integral_states", f"not among the design states: {', '.join(missing)}")
    inputs = design_inputs(model, cond, res.G)
    if not inputs:
        res.design_error = "no actuator has any effect at this trim"
        return res
    try:
        res.continuous = design_lqr(A, B, states, [], inputs, res.state_dev, res.input_dev, lin.integral_time_s)
        res.discrete = design_lqr(A, B, states, integral, inputs, res.state_dev, res.input_dev,
                                  lin.integral_time_s, lin.sample_time_s)
    except (ValueError, np.linalg.LinAlgError) as exc:
        # python-control reports a Riccati equation without a stabilising solution this way
        res.continuous = res.discrete = None
        res.design_error = f"LQR design failed (uncontrollable unstable or marginal modes?): {exc}"
    return res


def make_controller(analysis: Analysis, design: LQRDesign, sample_time_s: float,
                    integral_time_s: float) -> LQRController:
    """The controller object of a design (allocation about the analysis's trim)."""
    alloc = build_allocator(analysis.model, analysis.G, analysis.trim.u, design.inputs, analysis.input_dev)
    limit = 2.0 * analysis.state_dev[design.integral] * integral_time_s
    return LQRController(analysis.model, analysis.trim.x, analysis.trim.u, design, alloc, sample_time_s, limit)


def controller_from_problem(problem: Problem, where: str = "", discrete: bool = True) -> LQRController:
    """The LQR (discrete LQI by default) with allocation for a problem with a ``linear`` section.

    Raises ``ProblemError`` for bad input and ``RuntimeError`` when the trim fails.
    """
    a = analyse(problem, where)
    if not a.trim.success:
        raise RuntimeError(f"no trim: residual {a.trim.residual:.3g} ({a.trim.message})")
    if a.design_error:
        raise RuntimeError(a.design_error)
    lin = problem.linear
    return make_controller(a, a.discrete if discrete else a.continuous, lin.sample_time_s, lin.integral_time_s)


def offset_state(problem: Problem, x_trim: np.ndarray) -> np.ndarray:
    """The trim displaced by the section's recovery offsets."""
    x0 = np.array(x_trim, float)
    x0[0:3] += problem.linear.offset_position_m
    x0[3:6] += np.radians(problem.linear.offset_euler_deg)
    return x0


@dataclass
class Recovery:
    """One nonlinear closed-loop run from the offset state back to the trim."""

    label: str
    trajectory: Trajectory
    errors: dict
    recovered: bool
    peak_undelivered: float = 0.0


def fly_recoveries(problem: Problem, a: Analysis) -> list[Recovery]:
    """The continuous LQR (closed-loop model, CVODES or RK4 per the problem) and the discrete
    LQI (sampled loop) flown from the offset state on the nonlinear model."""
    lin = problem.linear
    cur = problem.environment.current_m_s
    ref = a.trim.x.copy()
    x0 = offset_state(problem, a.trim.x)
    out = []
    cont = make_controller(a, a.continuous, lin.sample_time_s, lin.integral_time_s)
    cl = closed_loop_model(a.model, cont, ref)
    dt = problem.simulation.dt_s if problem.simulation else 0.05
    tr = simulate(cl, x0, lambda t: np.zeros((a.model.nu, len(t))), lin.recovery_duration_s, dt, "rk4", cur)
    out.append(_judge("continuous LQR", tr, ref, a.continuous.states, lin))
    disc = make_controller(a, a.discrete, lin.sample_time_s, lin.integral_time_s)
    tr_d = fly_sampled(a.model, disc, x0, ref, lin.recovery_duration_s, current=cur)
    rec = _judge(f"discrete LQ{'I' if a.discrete.integral else 'R'} (T = {lin.sample_time_s:g} s)", tr_d, ref,
                 a.discrete.states, lin)
    out.append(rec)
    return out


def _judge(label, tr, ref, states, lin) -> Recovery:
    if not tr.ok:
        return Recovery(label, tr, {}, False)
    err = recovery_errors(tr, ref, states)
    ok = err["final_position_error_m"] <= lin.recovery_tol_m and err["final_attitude_error_deg"] <= lin.recovery_tol_deg
    return Recovery(label, tr, err, bool(ok), float(tr.stats.get("peak_undelivered", 0.0)))

