"""A problem file's ``mpc`` section turned into the closed loop's parts, and the run itself.

:func:`build_loop` checks everything that can be wrong with the problem (a missing
solution file, an unknown CP, a missing ``linear`` section for the LQR) before any model
is built, raising :class:`~cyclo_ocp.spec.ProblemError`; :func:`run_problem` flies it.
Units: the schema's edge units (deg, rpm) are converted here, SI from then on.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..names import NX
from ..spec.errors import ProblemError
from ..spec.schema import Problem
from ..units import DEG, RPM

SOLVE_HINT = "python -m cyclo_ocp.solve {problem} --out {out}"


def _solve_hint(path: Path) -> str:
    """How to make the missing solution: a solve writes ``DIR/solution.json``, so only a path of that form
    has a ready command (``runs/solve/heave/solution.json``: the problem is named after its folder)."""
    folder = path.parent
    if path.name == "solution.json" and folder.name and folder != Path(folder.anchor):
        return "produce it first with " + SOLVE_HINT.format(problem=f"problems/{folder.name}.yaml", out=folder)
    return ("produce it first with " + SOLVE_HINT.format(problem="PROBLEM.yaml", out="DIR")
            + " (it writes DIR/solution.json) and point mpc.track_solution at that file")


@dataclass
class LoopParts:
    """Everything :func:`cyclo_ocp.nmpc.loop.run_loop` needs, built from a problem."""

    problem: Problem
    vehicle: object
    pm: object
    controller: object
    ekf: object
    plant: object
    waves: object
    current: object
    noise: object
    reference: object
    x0: np.ndarray
    settings: object
    fallback: object
    u0_vehicle: np.ndarray | None
    build_s: float = 0.0
    info: dict = field(default_factory=dict)
    predictor: object = None      # what the preview is told of the waves (None: the true field)
    detector: object = None       # the CP fault detector (fdi.py), when mpc.fault_detection is on


def check_section(problem: Problem, where: str):
    """The problem's ``mpc`` section, after the checks that need no model."""
    sec = problem.mpc
    if sec is None:
        raise ProblemError(where, "mpc", "the problem has no 'mpc' section")
    if sec.settling_s >= sec.duration_s:
        raise ProblemError(where, "mpc.settling_s", f"{sec.settling_s:g} s is not before the end of the run "
                                                     f"({sec.duration_s:g} s)")
    if sec.controller == "lqr" and problem.linear is None:
        raise ProblemError(where, "mpc.controller", "lqr needs the problem's 'linear' section (the trim and design)")
    if sec.controller == "lqr" and abs(problem.linear.sample_time_s - sec.sample_time_s) > 1e-12:
        raise ProblemError(where, "linear.sample_time_s", f"{problem.linear.sample_time_s:g} s: the discrete LQR "
                                                          f"must run at mpc.sample_time_s ({sec.sample_time_s:g} s)")
    if sec.heading == "free" and (sec.track_solution is not None or sec.controller == "lqr"):
        raise ProblemError(where, "mpc.heading", "free heading is for the NMPC holding a point (no "
                                                 "track_solution, controller nmpc)")
    if sec.track_solution is not None:
        path = Path(sec.track_solution)
        if not path.is_file():
            raise ProblemError(where, "mpc.track_solution", f"{path} not found: {_solve_hint(path)}")
    if isinstance(sec.control_blocks, list) and (sum(sec.control_blocks) != sec.horizon_intervals
                                                 or min(sec.control_blocks, default=0) < 1):
        raise ProblemError(where, "mpc.control_blocks", f"{sec.control_blocks} must be positive and sum to "
                                                        f"horizon_intervals ({sec.horizon_intervals})")
    if sec.backend == "c":
        for key, value, need in (("controller", sec.controller, "nmpc"), ("mode", sec.mode, "rti"),
                                 ("qp_solver", sec.qp_solver, "daqp")):
            if value != need:
                raise ProblemError(where, f"mpc.{key}", f"{value}: backend c runs the NMPC's real-time iteration "
                                                        f"with DAQP only (mpc.{key}: {need})")
        if sec.heading == "free":  # the exported step costs position in NED only (nmpc/rti.py)
            raise ProblemError(where, "mpc.heading", "free: backend c holds a fixed heading only (mpc.heading: hold)")
        if sec.fault_detection.enabled:
            raise ProblemError(where, "mpc.fault_detection.enabled",
                               "true: backend c has no fault detector yet (use backend python)")
    if sec.qp_warm_start and sec.qp_solver != "daqp":
        raise ProblemError(where, "mpc.qp_warm_start", f"true: the warm start is DAQP's (qp_solver: {sec.qp_solver})")
    if sec.waves.kind != "none" and sec.waves.hs_m <= 0:
        raise ProblemError(where, "mpc.waves.hs_m", f"waves of kind {sec.waves.kind} need a height > 0")
    pe = sec.preview_error
    if sec.preview_source == "sensor" and (pe.delay_s or pe.phase_noise_deg or pe.amplitude_noise):
        raise ProblemError(where, "mpc.preview_error", "applies to the oracle preview only; "
                                                       "preview_source: sensor has the errors of its sensor")
    return sec


def mpc_settings(sec):
    from .controller import MPCSettings

    w = sec.weights
    return MPCSettings(
        horizon=sec.horizon_intervals, sample_time_s=sec.sample_time_s, mode=sec.mode, qp_solver=sec.qp_solver,
        qp_warm_start=sec.qp_warm_start,
        max_sqp_iter=sec.max_sqp_iter, sqp_tol=sec.sqp_tol,
        w_position=tuple(w.position), w_attitude=tuple(w.attitude), w_velocity=tuple(w.velocity),
        terminal_factor=w.terminal_factor, w_control=w.control, w_power=w.power, w_rate=w.rate,
        cp_rate_limit_rad_s2=sec.rate_limits.cp_rpm_s * RPM, fin_rate_limit_rad_s=sec.rate_limits.fin_deg_s * DEG,
        screw_rate_limit_rad_s2=sec.rate_limits.screw_rpm_s * RPM, soft_roll_pitch_rad=sec.soft_tilt_deg * DEG,
        w_slack=sec.slack_weight, w_slack_linear=sec.slack_weight_linear, preview=sec.preview,
        blocks=control_blocks(sec.control_blocks, sec.horizon_intervals),
        position_frame="reference" if sec.heading == "free" else "ned")


def control_blocks(spec, horizon: int) -> tuple:
    """The block lengths of ``mpc.control_blocks`` (auto: 1, 1, 1, 2, 3, 4, 8, 16, ... cut to fit)."""
    if spec == "none":
        return ()
    if spec != "auto":
        return tuple(int(b) for b in spec)
    seq, out = [1, 1, 1, 2, 3, 4], []
    while sum(out) < horizon:
        nxt = seq[len(out)] if len(out) < len(seq) else 2 * out[-1]
        out.append(min(nxt, horizon - sum(out)))
    return tuple(out)


def _fault_index(vehicle, sec, where: str):
    if sec.fault.cp is None:
        return None
    names = [cp.name for cp in vehicle.cps]
    if sec.fault.cp not in names:
        known = ", ".join(names) if names else "none: the vehicle has no CPs"
        raise ProblemError(where, "mpc.fault.cp", f"unknown CP '{sec.fault.cp}' (known: {known})")
    return names.index(sec.fault.cp)


def _reference(problem: Problem, sec, pm, where: str):
    from .reference import HoldPoint, TrackSolution

    if sec.track_solution is None:
        hold = np.zeros(NX)
        hold[0:3] = sec.hold_position_m if sec.hold_position_m is not None else problem.initial.position_m
        hold[5] = sec.hold_heading_deg * DEG
        if sec.heading == "free":
            from .weather import HoldingPower, WeatherSettings, WeatherVaneReference

            sector = None if sec.heading_sector_deg is None else tuple(a * DEG for a in sec.heading_sector_deg)
            ws = WeatherSettings(sector_rad=sector)
            # the least-power choice needs the prediction model (None: a set-up check only)
            power = HoldingPower(pm, ws) if pm is not None else None
            return WeatherVaneReference(HoldPoint(hold), ws, sec.sample_time_s, power)
        return HoldPoint(hold)
    from ..ocp.solution import Solution

    try:
        sol = Solution.load(sec.track_solution)
    except Exception as exc:  # noqa: BLE001  (any unreadable file is bad input)
        raise ProblemError(where, "mpc.track_solution", f"cannot read {sec.track_solution}: {exc}") from None
    names = list(getattr(sol, "control_names", []) or [])
    veh_names = [c.key for c in pm.vehicle.channels]
    if names[:len(veh_names)] != veh_names:
        raise ProblemError(where, "mpc.track_solution", f"the solution's controls {names} are not those of "
                                                        f"{pm.vehicle.name} ({veh_names})")
    return TrackSolution(sol, pm.from_vehicle, pm.vehicle.nu)


class LQRAdapter:
    """The linear design's LQR (with allocation) behind the NMPC's interface, for the loop."""

    def __init__(self, lqr, pm, settings, reference_state):
        self.lqr, self.m, self.s = lqr, pm, settings
        self.N = settings.horizon
        self.nu = pm.nu
        self.X = None
        self.U = None
        self.u_prev = np.zeros(pm.nu)
        self.ref_state = np.asarray(reference_state, float)
        self.k = 0

    def initialise(self, x_hat, u_guess=None):
        self.lqr.reset()
        self.k = 0

    def set_cp_fault(self, index: int) -> None:
        pass  # the design knows of no fault: it is told nothing

    def shift(self, P_last=None):
        pass

    def control(self, x_hat, P, Xref, Uref=None):
        from .controller import StepInfo

        t = self.k * self.s.sample_time_s
        self.k += 1
        ref = self.lqr.reference(position=Xref[0, 0:3], heading=Xref[0, 5])
        t0 = time.perf_counter()
        u = np.asarray(self.lqr.control(t, x_hat, ref), float)
        uc = self.m.from_vehicle(u)
        self.u_prev = uc.copy()
        return uc, StepInfo(True, "lqr", 0, 0.0, time.perf_counter() - t0)


def build_loop(problem: Problem, where: str, progress_note=None) -> LoopParts:
    """All the loop's parts for ``problem`` (bad input raises ``ProblemError``)."""
    from ..spec.prepare import load_model
    from .controller import NMPC
    from .disturbances import CurrentSettings, GaussMarkovCurrent, NoiseSettings
    from .estimator import CurrentEKF, EKFSettings
    from .fallback import Fallback
    from .loop import LoopSettings
    from .plant import PlantSettings, build_plant
    from .prediction import PredictionSettings, build_prediction
    from .waves import PredictedWaves, PreviewError, WaveField, WaveSettings

    from .threads import limit_blas_threads

    t_start = time.perf_counter()
    sec = check_section(problem, where)
    limit_blas_threads(1)
    vehicle = load_model(problem, where)
    fault = _fault_index(vehicle, sec, where)
    seed = sec.seed
    dt = sec.sample_time_s
    s = mpc_settings(sec)
    pm = build_prediction(vehicle, dt, PredictionSettings(jit=sec.jit, sensitivities=sec.sensitivities))
    reference = _reference(problem, sec, pm, where)
    wv = sec.waves
    waves = WaveField(WaveSettings(kind=wv.kind, significant_height_m=wv.hs_m, peak_period_s=wv.tp_s,
                                   direction_deg=wv.direction_deg, gamma=wv.gamma, components=wv.components,
                                   water_depth_m=wv.water_depth_m, seed=seed + 1))
    pe = sec.preview_error
    err = PreviewError(delay_s=pe.delay_s, phase_noise_rad=pe.phase_noise_deg * DEG,
                       amplitude_noise=pe.amplitude_noise, confidence=pe.confidence, seed=seed)
    predictor = None if err.perfect else PredictedWaves(waves, err)
    if sec.preview_source == "sensor":
        predictor = _sensor_predictor(problem, sec, waves, seed)
    plant = build_plant(vehicle, waves, dt, PlantSettings(perturbation=sec.plant.perturbation,
                                                          cp_map=sec.plant.cp_map, seed=seed),
                        problem.vehicle.overrides, problem.vehicle.neutral_buoyancy)
    current = GaussMarkovCurrent(CurrentSettings(mean_m_s=tuple(problem.environment.current_m_s),
                                                 sigma_m_s=sec.current.sigma_m_s,
                                                 time_constant_s=sec.current.time_constant_s),
                                 np.random.default_rng([seed, 2]))
    nz = sec.noise
    noise = NoiseSettings(nz.position_m, nz.attitude_deg * DEG, nz.velocity_m_s, nz.rate_deg_s * DEG)
    est = sec.estimator
    ekf = CurrentEKF(pm, EKFSettings(current_walk_m_s=est.current_walk_m_s,
                                     initial_current_m_s=est.initial_current_sigma_m_s, enabled=est.enabled),
                     noise.sigmas())
    x0 = np.zeros(NX)
    ini = problem.initial
    x0[0:3] = ini.position_m
    x0[3:6] = np.radians(ini.euler_deg)
    x0[6:9] = ini.velocity_m_s
    x0[9:12] = np.radians(ini.rates_deg_s)
    lqr = None
    info = {}
    if problem.linear is not None:
        from ..linear.problem import controller_from_problem

        try:
            lqr = controller_from_problem(problem, where)
        except RuntimeError as exc:
            if sec.controller == "lqr":
                raise ProblemError(where, "linear", f"no LQR for this problem: {exc}") from None
            info["linear_fallback"] = f"unavailable: {exc}"
    u0 = None
    if sec.controller == "lqr":
        controller = LQRAdapter(lqr, pm, s, reference.states([0.0])[0])
        u0 = np.asarray(lqr.u_trim, float)
    else:
        controller = NMPC(pm, s)
        if lqr is not None:
            u0 = np.asarray(lqr.u_trim, float)
    if sec.backend == "c":
        from ..ocp.jit import compiler, jit_flags
        from .c_backend import c_parts
        from .export import EXPORT_FLAGS

        if compiler() is None:
            raise ProblemError(where, "mpc.backend", "c needs a C compiler (CC or cc on the path)")
        controller, ekf, c_info = c_parts(controller, ekf, jit_flags(EXPORT_FLAGS))
        info["c_library"] = {k: c_info[k] for k in ("cached", "compile_s") if k in c_info}
    fallback = Fallback(sec.horizon_intervals, linear=lqr if sec.controller == "nmpc" else None)
    settings = LoopSettings(duration_s=sec.duration_s, settling_s=sec.settling_s, seed=seed, fault_cp=fault,
                            fault_time_s=sec.fault.time_s, fault_told=sec.fault.told)
    info.update({"compiled_jacobian": bool(pm.compiled), "linear_controller": lqr is not None,
                 "backend": sec.backend})
    detector = None
    fd = sec.fault_detection
    if fd.enabled and sec.controller == "nmpc" and pm.n_cp:
        from .fdi import CPFaultDetector, FDISettings

        fdi = FDISettings(True, fd.threshold, fd.drift, fd.separation, fd.model_error_velocity_m_s,
                          fd.model_error_rate_deg_s * DEG)
        detector = CPFaultDetector(pm, fdi, noise.sigmas())
    return LoopParts(problem, vehicle, pm, controller, ekf, plant, waves, current, noise, reference, x0,
                     settings, fallback, u0, time.perf_counter() - t_start, info, predictor, detector)


def _sensor_predictor(problem: Problem, sec, waves, seed: int):
    """The up-wave sensor predictor of ``mpc.wave_sensor``, placed up-wave of the station."""
    from .wave_prediction import SensorPredictor, SensorSettings

    ws = sec.wave_sensor
    station = sec.hold_position_m if sec.hold_position_m is not None else problem.initial.position_m
    wp = 2 * np.pi / sec.waves.tp_s
    return SensorPredictor(waves, station[:2], SensorSettings(
        distance_m=ws.distance_m, noise_m=ws.noise_m, window_s=ws.window_s, sample_s=ws.sample_s,
        n_frequencies=ws.n_frequencies, band_rad_s=(0.5 * wp, 3.0 * wp), ridge=ws.ridge,
        confidence=ws.confidence, seed=seed))


def run_parts(parts: LoopParts, progress=None, **overrides):
    """Fly the loop of ``parts`` (``overrides`` replace fields of its LoopSettings)."""
    from dataclasses import replace

    from .loop import run_loop

    settings = replace(parts.settings, **overrides) if overrides else parts.settings
    return run_loop(parts.pm, parts.controller, parts.ekf, parts.plant, parts.waves, parts.current, parts.noise,
                    parts.reference, parts.x0, settings, parts.fallback, progress, parts.u0_vehicle,
                    parts.predictor, detector=parts.detector)


def target_checks(sec, m: dict) -> dict:
    """Each target of the section against the measured figure: value, limit, met."""
    pairs = {"position_rms_m": "position_error_rms_m", "position_max_m": "position_error_max_m",
             "depth_rms_m": "depth_error_rms_m", "heading_rms_deg": "heading_error_rms_deg"}
    out = {}
    for key, fig in pairs.items():
        limit = getattr(sec.targets, key)
        if limit is None:
            continue
        value = m.get(fig)
        out[key] = {"value": value, "limit": limit,
                    "met": bool(value is not None and math.isfinite(value) and value <= limit)}
    return out


def targets_met(targets: dict, oscillation: dict | None) -> bool | None:
    """Every target met and no sustained oscillation (None: the section sets no target).

    A limit cycle is not a held station, whatever its RMS figures say."""
    if not targets:
        return None
    return all(v["met"] for v in targets.values()) and oscillation is None


def heading_summary(reference) -> dict:
    """A free heading's rule and its estimated holding power, chosen against held (summary.json)."""
    if not hasattr(reference, "summary"):
        return {}
    out = reference.summary()
    out.pop("heading_reference_final_deg", None)   # the loop's own record of it is kept
    return out
