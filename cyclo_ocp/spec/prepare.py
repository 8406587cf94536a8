"""From a validated problem to what the library flies: vehicle, initial state, trim, schedule."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim.integrate import Trajectory, simulate, state_vector
from ..sim.metrics import manoeuvre_figures
from ..sim.schedule import ControlSchedule, ScheduleError, build_schedule
from ..vehicle.autopilot import AutopilotSettings, closed_loop
from ..vehicle.config import CPModelScale, VehicleConfig, VehicleConfigError, load_vehicle_config
from ..vehicle.model import VehicleModel, model_for
from ..vehicle.trim import Trim, solve_trim
from .errors import ProblemError
from .schema import Problem


@dataclass
class Prepared:
    """Everything needed to fly a problem (or to seed an OCP with it)."""

    model: VehicleModel          # open-loop model (the OCP's model)
    flown: VehicleModel          # the model that is integrated (with the autopilot, if any)
    x0: np.ndarray
    u0: np.ndarray
    schedule: ControlSchedule
    trim: Trim | None


def load_model(problem: Problem, where: str) -> VehicleModel:
    """The CasADi model of the problem's vehicle section (cached per configuration)."""
    try:
        cfg = load_vehicle_config(problem.vehicle.name, problem.vehicle.overrides, problem.vehicle.neutral_buoyancy)
    except VehicleConfigError as exc:
        key = exc.key
        if key in problem.vehicle.overrides:
            key = f"vehicle.overrides.{key}"
        elif key not in ("vehicle", "extends"):
            key = f"vehicle ({problem.vehicle.name}): {key}"
        else:
            key = "vehicle.name"
        raise ProblemError(where, key, str(exc)) from None
    return model_for(with_cp_scale(cfg, problem))


def with_cp_scale(cfg: VehicleConfig, problem: Problem) -> VehicleConfig:
    """``cfg`` with the problem's CP force and power factors (unchanged when both are 1)."""
    sec = problem.vehicle
    if sec.cp_thrust_scale == 1.0 and sec.cp_power_scale == 1.0:
        return cfg
    return cfg.model_copy(update={"cp_scale": CPModelScale(thrust=sec.cp_thrust_scale, power=sec.cp_power_scale)})


def check_channels(model: VehicleModel, keys: list[str], where: str, field: str) -> None:
    for i, key in enumerate(keys):
        try:
            model.channel_index(key)
        except KeyError:
            raise ProblemError(where, f"{field}.{i}", f"unknown control '{key}' for {model.name}") from None


def keyframes(problem: Problem) -> list[tuple[float, dict]]:
    return [(k.t_s, k.values()) for k in problem.controls.schedule]


def autopilot_settings(problem: Problem, pitch_trim_rad: float) -> AutopilotSettings:
    ap = problem.autopilot
    return AutopilotSettings(depth_m=ap.depth_m, channels=tuple(ap.channels),
                             k_depth_deg_per_m=ap.k_depth_deg_per_m, max_pitch_deg=ap.max_pitch_deg,
                             k_pitch=ap.k_pitch, k_pitch_rate_s=ap.k_pitch_rate_s,
                             pitch_trim_rad=float(pitch_trim_rad))


def prepare(problem: Problem, where: str) -> Prepared:
    """Build the model, trim if asked, and turn the schedule into SI controls."""
    model = load_model(problem, where)
    ini = problem.initial
    x0 = state_vector(ini.position_m, np.radians(ini.euler_deg), ini.velocity_m_s, np.radians(ini.rates_deg_s))
    frames = keyframes(problem)
    try:
        # keyframes at t = 0 set the feed-forward from which the trim starts
        u0 = build_schedule(frames, problem.controls.interpolation, model, np.zeros(model.nu))(0.0)
    except ScheduleError as exc:
        raise ProblemError(where, exc.key, str(exc)) from None
    trim = None
    if ini.trim is not None:
        check_channels(model, ini.trim.controls, where, "initial.trim.controls")
        trim = solve_trim(model, ini.velocity_m_s[0], ini.trim.controls, u0, ini.position_m,
                          math.radians(ini.euler_deg[2]), ini.trim.level)
        x0, u0 = trim.x, trim.u
    sched = build_schedule(frames, problem.controls.interpolation, model, u0)  # keys and limits already checked
    flown = model
    if problem.autopilot is not None:
        check_channels(model, problem.autopilot.channels, where, "autopilot.channels")
        flown = closed_loop(model, autopilot_settings(problem, x0[4]))
    return Prepared(model, flown, x0, u0, sched, trim)


def fly(problem: Problem, prep: Prepared, integrator: str | None = None, dt: float | None = None) -> Trajectory:
    """Integrate the prepared problem over its ``simulation`` section."""
    sim = problem.simulation
    integ = integrator or sim.integrator
    return simulate(prep.flown, prep.x0, prep.schedule.sample, sim.duration_s, dt or sim.dt_s, integ,
                    problem.environment.current_m_s, problem.controls.interpolation, sim.rtol, sim.atol,
                    prep.schedule.switch_times())


def edge_controls(model: VehicleModel, u: np.ndarray) -> dict:
    """SI controls as the problem-file keys (deg, rpm)."""
    return {c.key: float(u[j] / c.to_si) for j, c in enumerate(model.channels)}


def energy_estimate_j(model: VehicleModel, t, x, u, current) -> float:
    """Shaft energy (J) of a sampled trajectory, trapezoidal in time."""
    t = np.asarray(t, float)
    n = len(t)
    _, P = model.loads.map(n)(np.asarray(x).T, np.asarray(u).T,
                              np.tile(np.asarray(current, float)[:, None], (1, n)))
    return float(np.trapezoid(np.array(P).sum(axis=0), t))


@dataclass
class SimulationResult:
    """A flown problem: what it was built from, the trajectory and the manoeuvre figures."""

    prepared: Prepared
    trajectory: Trajectory
    figures: dict

    @property
    def ok(self) -> bool:
        return self.trajectory.ok


def simulate_problem(problem: Problem, where: str = "", integrator: str | None = None) -> SimulationResult:
    """Prepare and fly a problem's ``simulation`` section; figures per its ``manoeuvre``."""
    if problem.simulation is None:
        raise ProblemError(where, "simulation", "the problem has no 'simulation' section")
    prep = prepare(problem, where)
    tr = fly(problem, prep, integrator)
    hull = prep.model.config.hull
    figs = manoeuvre_figures(tr, problem.manoeuvre, hull.length_m.value, hull.diameter_m.value) \
        if tr.ok and len(tr.t) > 2 else {}
    return SimulationResult(prep, tr, figs)
