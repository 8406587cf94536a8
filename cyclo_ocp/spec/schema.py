"""The one problem schema shared by every command (simulate, solve, reproduce, ...).

A problem file is YAML. Degrees and rpm appear only here, with ``_deg``/``_rpm`` names;
everything is converted to SI when the problem is turned into model inputs.
Unknown keys are errors, so a typo never silently falls back to a default, and every
number must be finite (NaN and infinity are refused wherever they appear).

Physical limits of the vehicle bound what a problem may ask for, so that an absurd
value is one line at load time rather than minutes of a solver that cannot succeed.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..names import STATE_KEYS
from ..vehicle.config import CP_SCALE_RANGE

# The CP surrogate is fitted for hub inflow up to 2.5 m/s (cyclo_ocp.sim.envelope; a
# test keeps the two equal), which is also Explorer's top speed (seed section 3.2): a
# current beyond it cannot be held against nor flown through with trusted forces.
MAX_SPEED_M_S = 2.5
MAX_RATE_DEG_S = 360.0       # body rates: a turn per second is far beyond the fins and CPs
MAX_HORIZONTAL_M = 1e5       # positions: beyond 100 km the run is not a manoeuvre
MAX_TIME_S = 3600.0          # one hour of simulated manoeuvre or optimal-control horizon
MAX_SAMPLES = 100_000        # output samples of one simulation (duration_s / dt_s)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


def _speed_at_most(v, limit: float, what: str):
    """``v`` (m/s), refused when its magnitude exceeds ``limit``."""
    speed = math.hypot(*v)
    if speed > limit:
        raise ValueError(f"{what} of {speed:.3g} m/s is beyond the {limit:g} m/s limit (Explorer's top speed "
                         f"and the CP surrogate's inflow envelope)")
    return v


class VehicleSection(_Strict):
    name: str = Field(min_length=1, description="shipped vehicle (explorer_sp, explorer_cp) or a YAML path")
    neutral_buoyancy: bool = Field(False, description="displacement = wet mass (seed section 4.1)")
    overrides: dict[str, float | list[float]] = Field(default_factory=dict,
        description="vehicle-file values by dotted key, e.g. hull.crossflow_drag_coefficient")
    cp_thrust_scale: float = Field(1.0, ge=CP_SCALE_RANGE[0], le=CP_SCALE_RANGE[1],
        description="factor on every CP force (surrogate, reference map, NMPC plant): a sensitivity study of the "
                    "CP model's error (docs/studies.md)")
    cp_power_scale: float = Field(1.0, ge=CP_SCALE_RANGE[0], le=CP_SCALE_RANGE[1],
        description="factor on every CP shaft power (and so on its reaction torque), as cp_thrust_scale")


class Environment(_Strict):
    current_m_s: tuple[float, float, float] = Field((0.0, 0.0, 0.0),
        description="constant ocean current in NED (north, east, down), at most 2.5 m/s")

    @field_validator("current_m_s")
    @classmethod
    def _current_limit(cls, v):
        return _speed_at_most(v, MAX_SPEED_M_S, "a current")


class TrimSection(_Strict):
    """Solve for a steady straight-and-level run at the initial speed before flying."""

    controls: list[str] = Field(min_length=1, description="problem-file keys of the controls to trim, e.g. screw_rpm")
    level: bool = Field(True, description="require zero depth rate")


class Initial(_Strict):
    position_m: tuple[float, float, float] = Field((0.0, 0.0, 5.0),
        description="initial NED position of the centre of buoyancy (north, east, depth)")
    euler_deg: tuple[float, float, float] = Field((0.0, 0.0, 0.0),
        description="initial roll, pitch, heading (zyx Euler angles)")
    velocity_m_s: tuple[float, float, float] = Field((0.0, 0.0, 0.0),
        description="initial body-frame velocity (surge u, sway v, heave w)")
    rates_deg_s: tuple[float, float, float] = Field((0.0, 0.0, 0.0),
                                                    description="initial body-frame angular rates (p, q, r)")
    trim: TrimSection | None = Field(None,
        description="trim the vehicle for steady straight running at the initial surge speed before flying")

    @field_validator("euler_deg")
    @classmethod
    def _pitch_range(cls, v):
        if not -89.0 < v[1] < 89.0:
            raise ValueError("pitch must lie within (-89, 89) deg (Euler-angle singularity)")
        return v

    @field_validator("position_m")
    @classmethod
    def _position_range(cls, v):
        return _position(v)

    @field_validator("velocity_m_s")
    @classmethod
    def _speed_limit(cls, v):
        return _speed_at_most(v, MAX_SPEED_M_S, "a speed")

    @field_validator("rates_deg_s")
    @classmethod
    def _rate_limit(cls, v):
        if max(abs(c) for c in v) > MAX_RATE_DEG_S:
            raise ValueError(f"body rates beyond {MAX_RATE_DEG_S:g} deg/s")
        return v


def _known_states(v):
    """``v`` (state keys, or a mapping keyed by them) unchanged, or the first unknown key refused."""
    for k in v or []:
        if k not in STATE_KEYS:
            raise ValueError(f"unknown state '{k}' (known: {', '.join(STATE_KEYS)})")
    return v


def _position(v):
    """A NED position (m) below the surface and within a manoeuvre's reach."""
    if v[2] < 0:
        raise ValueError(f"depth {v[2]:g} m is above the surface (the model has no free surface): need >= 0")
    if max(abs(c) for c in v) > MAX_HORIZONTAL_M:
        raise ValueError(f"positions beyond {MAX_HORIZONTAL_M:g} m")
    return v


class Keyframe(BaseModel):
    """One row of the control schedule: ``t_s`` and any subset of the vehicle's control keys."""

    model_config = ConfigDict(extra="allow", allow_inf_nan=False)
    t_s: float = Field(ge=0, description="time of this keyframe from the start of the run")

    @model_validator(mode="after")
    def _finite_values(self):
        for key, value in (self.model_extra or {}).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not abs(value) < 1e300:
                raise ValueError(f"{key}: expected a finite number, got {str(value)[:40]}")
        return self

    def values(self) -> dict[str, float]:
        return dict(self.model_extra or {})


class Controls(_Strict):
    interpolation: Literal["constant", "linear"] = Field("constant",
        description="hold each keyframe until the next (constant) or ramp between them (linear)")
    schedule: list[Keyframe] = Field(default_factory=list,
        description="keyframes in time order; a control not named keeps its previous (or trimmed) value")

    @field_validator("schedule")
    @classmethod
    def _sorted(cls, v):
        times = [k.t_s for k in v]
        if times != sorted(times):
            raise ValueError("keyframe times must be non-decreasing")
        return v


class Simulation(_Strict):
    duration_s: float = Field(gt=0, le=MAX_TIME_S, description="length of the run")
    dt_s: float = Field(0.05, gt=0, le=10.0, description="output step; also the fixed step of rk4")
    integrator: Literal["cvodes", "rk4"] = Field("cvodes",
        description="cvodes: adaptive BDF (tolerances below); rk4: fixed step dt_s")
    rtol: float = Field(1e-8, gt=0, lt=1, description="CVODES relative tolerance")
    atol: float = Field(1e-9, gt=0, lt=1, description="CVODES absolute tolerance")

    @model_validator(mode="after")
    def _samples(self):
        if self.duration_s / self.dt_s > MAX_SAMPLES:
            raise ValueError(f"duration_s / dt_s = {self.duration_s / self.dt_s:.3g} output samples, "
                             f"more than {MAX_SAMPLES}: lengthen dt_s")
        return self


class Autopilot(_Strict):
    """Depth keeping with the planes, standing in for the vehicle's own controller."""

    depth_m: float = Field(ge=0, description="depth to hold")
    channels: list[str] = Field(default_factory=lambda: ["elevator_deg"], min_length=1,
        description="plane channels the autopilot drives (added to their scheduled feed-forward)")
    k_depth_deg_per_m: float = Field(5.0, ge=0, description="commanded pitch per metre of depth error (small errors)")
    max_pitch_deg: float = Field(15.0, gt=0, lt=60, description="limit of the commanded pitch (smooth saturation)")
    k_pitch: float = Field(3.0, ge=0, description="plane rad per rad of pitch error")
    k_pitch_rate_s: float = Field(3.0, ge=0, description="plane rad per rad/s of pitch rate")


class Manoeuvre(_Strict):
    """Which manoeuvre figures the summary reports (the quantities the paper publishes)."""

    kind: Literal["none", "straight", "turning_circle", "uturn", "heave"] = Field("none",
        description="which figures the summary reports: steady-turn, U-turn, heave or straight-run figures")
    steady_window_s: float = Field(60.0, gt=0, description="turning circle: tail of the run that counts as steady")
    heading_change_deg: float = Field(180.0, gt=0, le=720,
                                      description="U-turn: the heading change that ends the manoeuvre")
    depth_change_m: float = Field(3.0, gt=0, description="heave: the depth change that ends the manoeuvre")




class TerminalEntry(_Strict):
    value: float = Field(description="final value in the state's unit (the key's suffix)")
    tol: float = Field(0.0, ge=0, description="half-width of the terminal box (0: equality)")


def checked_ipopt_options(v: dict) -> dict:
    """IPOPT options with numbers parsed; ValueError naming a misspelt or invalid option."""
    from .ipopt_options import known_options, option_issue

    out = {}
    for name, value in v.items():
        kind = known_options().get(name, {}).get("type")
        if kind in ("real", "integer") and isinstance(value, str):
            try:  # YAML reads 1e-6 (no dot) as a string
                value = float(value)
            except ValueError:
                pass
        issue = option_issue(name, value)
        if issue:
            raise ValueError(f"{name}: {issue}")
        out[name] = int(value) if kind == "integer" else value
    return out


class MeshSection(_Strict):
    scheme: Literal["radau", "legendre", "hermite-simpson"] = Field("radau",
        description="collocation points: Legendre-Gauss-Radau, Legendre-Gauss, or Hermite-Simpson")
    degree: int = Field(3, ge=1, le=9, description="collocation polynomial degree (Radau/Legendre)")
    intervals: int = Field(50, ge=2, le=400, description="number of mesh intervals of the first round")
    coarse_intervals: int | None = Field(10, ge=2, le=400, description="first solve on this many intervals and "
                                         "start the first round from its optimum (fewer iterations); null: off")
    threads: int = Field(1, ge=1, le=64, description="threads evaluating the per-point functions (CasADi map); "
                         "2 on a 2-core machine: CP heave at N = 50 in 1.11-1.15 s instead of 1.25-1.28 s (docs/speed.md); "
                         "keep 1 for multi-start and sweeps, which already use every core")
    coarse_tol: float | None = Field(None, gt=0, lt=1, description="IPOPT tol of the coarse solve (null: the fine "
                                     "solve's tol); 1e-3 is faster on most shipped problems but may change the "
                                     "local optimum")
    coarse_ipopt: dict[str, float | int | str] = Field(default_factory=dict, description="IPOPT options of the "
                                     "coarse solve only, over ocp.ipopt (e.g. {mu_strategy: monotone, mu_init: "
                                     "0.01}: the CP heave's coarse start in 46 instead of 127 iterations, to "
                                     "another local optimum, docs/speed.md)")
    coarse_duals: bool = Field(False, description="start the fine solve from the coarse optimum's multipliers too "
                               "(moved to the fine mesh; IPOPT warm start, monotone barrier from 1e-5): CP U-turn "
                               "at N = 50 in 34 instead of 56 fine iterations (docs/speed.md)")
    tf_layout: Literal["single", "stage"] = Field("single", description="free final time as one variable "
        "(single) or one copy per mesh point tied by tf_k = tf_k+1 (stage: a banded KKT matrix; 39 % less linear "
        "algebra per iteration on the CP heave at N = 100, none at N = 50; another local optimum, docs/speed.md)")
    state_bounds: Literal["all", "mesh"] = Field("all", description="state bounds at every mesh and collocation "
        "point (all), or at the mesh points only as rockit does (mesh: between them the collocation polynomial may "
        "leave the bounds; the fin heave in fewer iterations, docs/speed.md)")
    controls: Literal["constant", "continuous"] = Field("constant",
        description="one value per interval (constant) or a polynomial through the control nodes (continuous)")
    expand: bool = Field(True, description="derivatives: casadi only: expand the NLP to SX")
    derivatives: Literal["structured", "casadi"] = Field(
        "structured", description="per-point derivatives assembled by the transcription, or CasADi's whole-NLP AD")
    jit: bool = Field(True, description="compile the per-point functions with the C compiler when there is one "
                                        "(cached on disk by a hash of the code: the first build of a CP vehicle "
                                        "takes seconds, then free; ~3x faster iterations); false: CasADi's VM")


    @field_validator("coarse_ipopt")
    @classmethod
    def _coarse_ipopt_options(cls, v):
        return checked_ipopt_options(v)

class VerificationSection(_Strict):
    position_tol_m: float = Field(0.05, gt=0,
        description="largest allowed distance between the re-simulated and collocated tracks")
    attitude_tol_deg: float = Field(1.0, gt=0,
        description="largest allowed attitude difference between re-simulation and collocation")
    velocity_tol_m_s: float = Field(0.02, gt=0, description="terminal velocity tolerance of the re-simulation")
    rate_tol_deg_s: float = Field(1.0, gt=0, description="terminal angular-rate tolerance of the re-simulation")
    max_refinements: int = Field(3, ge=0, le=10, description="mesh-refinement rounds after the first solve")
    max_intervals: int = Field(400, ge=2, le=800, description="cap on the number of mesh intervals")


class ReferenceCheckSection(_Strict):
    enabled: bool = Field(True, description="re-fly the optimum's controls with the reference blade-element CP map "
                                            "(summary.json reference_check; vehicles with CPs only)")
    energy_tol_pct: float = Field(5.0, gt=0,
        description="warn when the energy on the reference CP map differs from the surrogate's by more (%)")
    position_tol_m: float | None = Field(None, gt=0,
        description="warn when the tracks differ by more (m); default: verification.position_tol_m")


class Corridor(_Strict):
    axis: Literal["x_m", "y_m", "depth_m"] = Field("y_m", description="the state the corridor bounds")
    center_m: float = Field(0.0, description="centre line of the corridor")
    half_width_m: float = Field(gt=0,
        description="half-width: |axis - center| <= half_width over the whole manoeuvre")


class KeepOut(_Strict):
    center_m: tuple[float, float] = Field(
        description="centre of an elliptical keep-out zone in the plan view (north, east)")
    semi_axes_m: tuple[float, float] = Field(
        description="semi-axes of the ellipse (north, east) that the CB must stay outside")


class PhaseSection(_Strict):
    """One phase of a multi-phase ``ocp`` (``ocp.phases``): its actuators, duration and end conditions."""

    name: str = Field(min_length=1, description="name of the phase (summary.json reports per phase)")
    actuators: list[str] = Field(min_length=1, description="what the phase may use: control keys (screw_rpm, "
                                 "cp1_rpm, ...), a CP (cp1: its speed and phase) or a group (screw, fins, cps); "
                                 "every other control is held at zero (or at this phase's fixed_controls)")
    duration_s: float | None = Field(None, gt=0, description="fixed duration of the phase; omit for a free one")
    duration_bounds_s: tuple[float, float] = Field((0.5, 600.0), description="bounds of a free duration")
    duration_guess_s: float | None = Field(None, gt=0, description="initial guess of the duration (default: the "
                                           "middle of [lower, min(upper, max(10 lower, 10 s))])")
    control_bounds: dict[str, tuple[float, float]] = Field(default_factory=dict,
        description="per control key, [lower, upper] in this phase (narrows ocp.control_bounds)")
    fixed_controls: dict[str, float] = Field(default_factory=dict,
        description="per control key, a value held over this phase (instead of zero for a control it does not use)")
    state_bounds: dict[str, tuple[float, float]] = Field(default_factory=dict,
        description="per state key, [lower, upper] over this phase (with ocp.state_bounds)")
    terminal: dict[str, TerminalEntry] = Field(default_factory=dict,
        description="per state key, the value at the end of this phase and its tolerance")

    @field_validator("state_bounds", "terminal")
    @classmethod
    def _state_keys(cls, v):
        return _known_states(v)

    @field_validator("duration_bounds_s")
    @classmethod
    def _ordered(cls, v):
        if not 0 <= v[0] < v[1]:
            raise ValueError("need 0 <= lower < upper")
        return v


class Cavitation(_Strict):
    enabled: bool = Field(False, description="path constraint: no CP blade reaches cavitation onset "
                          "(sigma + Cp_min >= margin at every CP's worst orbit station, sigma at the depth)")
    margin: float = Field(0.0, ge=0, le=10, description="required sigma + Cp_min (cavitation-number units)")
    atmospheric_pressure_pa: float = Field(101325.0, gt=0, description="pressure at the free surface")
    vapour_pressure_pa: float = Field(2339.0, ge=0, description="vapour pressure of the water (20 C: 2339 Pa)")


class OCPSection(_Strict):
    """What to optimise; the ``mesh`` says how it is transcribed."""

    objective: Literal["min_time", "min_energy", "weighted"] = Field(
        description="min_time: final time; min_energy: shaft energy; weighted: both (weights below)")
    time_weight: float = Field(1.0, ge=0, description="weighted: J = time_weight tf + energy_weight_per_Wh E")
    energy_weight_per_Wh: float = Field(1.0, ge=0, description="weighted: weight of one Wh of shaft energy")
    control_rate_weights: dict[str, float] = Field(default_factory=dict,
        description="per control key, weight of its squared rate (smooths the controls)")
    final_time_s: float | None = Field(None, gt=0, le=MAX_TIME_S, description="fixed final time; omit for free time")
    final_time_bounds_s: tuple[float, float] = Field((0.5, 600.0), description="bounds of a free final time")
    final_time_guess_s: float | None = Field(None, gt=0, le=MAX_TIME_S,
        description="initial guess of the final time (default: the simulation duration)")
    control_bounds: dict[str, tuple[float, float]] = Field(default_factory=dict,
        description="per control key, [lower, upper] in its unit, inside the vehicle's limits")
    fixed_controls: dict[str, float] = Field(default_factory=dict,
        description="per control key, a value held over the whole manoeuvre")
    rate_limits: dict[str, float] = Field(default_factory=dict,
                                          description="per control key, |rate| limit in its unit per second "
                                                      "(deg/s, rpm/s); such controls become actuator states")
    state_bounds: dict[str, tuple[float, float]] = Field(default_factory=dict,
        description="per state key (x_m, depth_m, pitch_deg, u_m_s, ...), [lower, upper] over the manoeuvre")
    terminal: dict[str, TerminalEntry] = Field(default_factory=dict,
                                               description="per state key, the final value and its tolerance")
    corridor: Corridor | None = Field(None, description="a band the track must stay in")
    keep_out: list[KeepOut] = Field(default_factory=list, description="elliptical obstacles in the plan view")
    cavitation: Cavitation = Field(default_factory=Cavitation,
                                   description="cavitation onset of the CP blades (docs/propeller_reference.md)")
    guess: Literal["simulate", "linear"] = Field("simulate",
        description="initial guess: a forward simulation of the controls schedule, or constant state")
    guess_file: str | None = Field(None, description="solution.json of an earlier solve (warm start)")
    starts: int = Field(1, ge=1, le=64,
        description="multi-start: solve from this many seeded guesses (the problem's own, then perturbed CP phases "
                    "and controls and a spread of final-time guesses) in parallel, verify each, keep the best "
                    "verified optimum (summary.json gains a multistart block)")
    accept_acceptable: bool = Field(False, description="count IPOPT's Solved_To_Acceptable_Level (its looser "
                                    "acceptable_* tolerances) as solved; false: such a solve is reported not optimal")
    mesh: MeshSection = Field(default_factory=MeshSection, description="how the OCP is transcribed")
    verification: VerificationSection = Field(default_factory=VerificationSection,
        description="how the optimum is checked by forward re-simulation")
    reference_check: ReferenceCheckSection = Field(default_factory=ReferenceCheckSection,
        description="how the optimum is re-flown on the reference CP model (the surrogate's own error)")
    ipopt: dict[str, float | int | str] = Field(default_factory=dict,
        description="IPOPT options passed through (e.g. max_iter, tol)")
    solver: Literal["ipopt", "fatrop"] = Field("ipopt",
        description="NLP solver: ipopt (measured default) or fatrop (the NLP in stage order, Riccati linear algebra; "
                    "needs mesh.derivatives: casadi and piecewise-constant controls; slower on the shipped problems, "
                    "docs/speed.md)")
    fatrop: dict[str, float | int | str | bool] = Field(default_factory=dict,
        description="fatrop options passed through (e.g. mu_init, max_iter) when solver is fatrop")
    phases: list[PhaseSection] = Field(default_factory=list,
        description="a mission of phases in time order (docs/phases.md): each with its own actuators, duration and "
                    "end conditions, states continuous across the boundaries; final_time_s / final_time_bounds_s "
                    "then bound the total time, terminal applies at the end of the last phase, mesh.intervals is "
                    "per phase")

    @field_validator("solver")
    @classmethod
    def _solver_needs(cls, v, info):
        mesh = info.data.get("mesh")
        if v == "fatrop" and mesh is not None:
            if mesh.derivatives != "casadi":
                raise ValueError("fatrop differentiates the NLP itself: set mesh.derivatives: casadi")
            if mesh.controls != "constant":
                raise ValueError("fatrop needs mesh.controls: constant (continuous controls join the stages)")
        return v

    @field_validator("state_bounds", "terminal")
    @classmethod
    def _state_keys(cls, v):
        return _known_states(v)

    @field_validator("terminal")
    @classmethod
    def _reachable(cls, v):
        for key, entry in v.items():
            if key in ("u_m_s", "v_m_s", "w_m_s") and abs(entry.value) > MAX_SPEED_M_S:
                raise ValueError(f"{key}: {entry.value:g} m/s is beyond the vehicle's {MAX_SPEED_M_S:g} m/s")
            if key == "depth_m" and entry.value + entry.tol < 0:
                raise ValueError(f"depth_m: {entry.value:g} m is above the surface")
        return v

    @field_validator("final_time_bounds_s")
    @classmethod
    def _ordered(cls, v):
        if not 0 < v[0] < v[1]:
            raise ValueError("need 0 < lower < upper")
        if v[1] > MAX_TIME_S:
            raise ValueError(f"upper bound beyond {MAX_TIME_S:g} s")
        return v

    @field_validator("ipopt")
    @classmethod
    def _ipopt_options(cls, v):
        return checked_ipopt_options(v)

    @field_validator("final_time_guess_s")
    @classmethod
    def _guess_within_bounds(cls, v, info):
        lo, hi = info.data.get("final_time_bounds_s") or (0.0, float("inf"))
        if v is not None and not lo <= v <= hi:
            raise ValueError(f"{v:g} s is outside final_time_bounds_s [{lo:g}, {hi:g}] (a guess is not clipped)")
        return v


class LinearSection(_Strict):
    """Trim, linearisation and LQR design, read by ``linearize`` (positions and heading from ``initial``)."""

    condition: Literal["hover", "cruise", "descent", "turn"] = Field(
        description="steady condition to trim: hover (at rest), cruise (level straight run), "
                    "descent (steady sink), turn (level steady turn of turn_radius_m)")
    speed_m_s: float = Field(0.0, ge=0, le=MAX_SPEED_M_S,
                             description="horizontal speed over the water (cruise, turn, descent)")
    descent_rate_m_s: float = Field(0.0, ge=-3, le=3, description="steady depth rate, positive down (descent)")
    turn_radius_m: float | None = Field(None, description="turn: radius of the steady turn, positive to starboard")
    fixed_controls: dict[str, float] = Field(default_factory=dict,
        description="per control key, a value held at the trim (edge units), e.g. screw_rpm: 0")
    cp_bias_rpm: float = Field(0.0, ge=0, description="least rotor speed of every CP at the trim, so that the "
                               "rotors keep control authority (their force goes as rpm squared)")
    max_tilt_deg: float = Field(30.0, ge=0, lt=89, description="bound on |roll| and |pitch| at the trim")
    trim_tol: float = Field(1e-8, gt=0, description="largest equation-of-motion residual accepted as a trim (SI)")
    outputs: list[str] = Field(default_factory=lambda: ["x_m", "y_m", "depth_m", "roll_deg", "pitch_deg",
                                                        "heading_deg"],
        description="state keys measured by the sensors (rows of C)")
    design_states: list[str] | None = Field(None, description="state keys the LQR regulates (default all 12; "
                                            "only x_m, y_m, depth_m, heading_deg may be left out)")
    max_state_deviation: dict[str, float] = Field(default_factory=dict,
        description="Bryson's rule: per state key, the acceptable deviation (edge units); defaults 0.5 m, 10 deg, "
                    "0.25 m/s, 5 deg/s")
    max_control_deviation: dict[str, float] = Field(default_factory=dict,
        description="Bryson's rule: per control key, the acceptable deviation (edge units); defaults 10 deg of "
                    "plane, 60 rpm, 45 deg of CP phase")
    integral_states: list[str] = Field(default_factory=list,
        description="state keys given integral action (LQI), e.g. depth_m, heading_deg")
    integral_time_s: float = Field(20.0, gt=0, description="Bryson's rule for the integrals: acceptable "
                                   "integrated error = max deviation x this time")
    sample_time_s: float = Field(0.5, gt=0, le=10, description="sample time of the discrete LQR (c2d + dlqr)")
    offset_position_m: tuple[float, float, float] = Field((0.0, 0.0, 0.5),
        description="recovery test: initial NED position offset from the trim (north, east, down)")
    offset_euler_deg: tuple[float, float, float] = Field((0.0, 0.0, 10.0),
        description="recovery test: initial roll, pitch, heading offset from the trim")
    recovery_duration_s: float = Field(60.0, gt=0, le=3600, description="recovery test: length of the run")
    recovery_tol_m: float = Field(0.05, gt=0, description="recovery test: position error accepted at the end")
    recovery_tol_deg: float = Field(1.0, gt=0, description="recovery test: attitude error accepted at the end")

    @field_validator("outputs", "integral_states", "design_states", "max_state_deviation")
    @classmethod
    def _state_keys(cls, v):
        return _known_states(v)

    @field_validator("design_states")
    @classmethod
    def _droppable(cls, v):
        dropped = set(STATE_KEYS) - set(v or STATE_KEYS)
        bad = dropped - {"x_m", "y_m", "depth_m", "heading_deg"}
        if bad:
            raise ValueError(f"only positions and heading may be left out of the design, not {', '.join(sorted(bad))}")
        return v

    @field_validator("max_state_deviation", "max_control_deviation")
    @classmethod
    def _positive(cls, v):
        for k, val in v.items():
            if not val > 0:
                raise ValueError(f"{k}: the deviation must be positive")
        return v


class MPCWeights(_Strict):
    position: tuple[float, float, float] = Field((20.0, 200.0, 40.0),
        description="cost per m^2 of north, east and down position error (per second of horizon); east is "
                  "heavier: at rest sway is reached only by rolling the CP thrust (docs/mpc.md)")
    attitude: tuple[float, float, float] = Field((5.0, 5.0, 40.0),
        description="cost per rad^2 of roll, pitch and heading error (heading as 2 sin(dpsi/2))")
    velocity: tuple[float, float, float, float, float, float] = Field((5.0, 5.0, 5.0, 1.0, 1.0, 5.0),
        description="cost per (m/s)^2 of u, v, w and per (rad/s)^2 of p, q, r")
    terminal_factor: float = Field(5.0, ge=0, description="the state weights at the end of the horizon, times this")
    control: float = Field(1e-3, ge=0, description="cost per (u / u_max)^2 of every control")
    power: float = Field(1e-3, ge=0, description="cost per (P / 100 W)^2 of the total shaft power")
    rate: float = Field(0.5, ge=0, description="cost per (du / (u_max dt))^2 of every control move")


class MPCRateLimits(_Strict):
    cp_rpm_s: float = Field(190.0, gt=0, description="limit on the rate of each Cartesian CP component "
                            "omega (cos, sin) of the phase (rpm/s)")
    fin_deg_s: float = Field(20.0, gt=0, description="limit on the rate of every plane (deg/s)")
    screw_rpm_s: float = Field(190.0, gt=0, description="limit on the rate of the screw (rpm/s)")


class MPCEstimator(_Strict):
    enabled: bool = Field(True, description="estimate the current (offset-free MPC); false: the controller "
                          "assumes still water")
    current_walk_m_s: float = Field(5e-3, gt=0, description="random-walk standard deviation of the estimated "
                                    "current per sample")
    initial_current_sigma_m_s: float = Field(0.3, gt=0, description="prior standard deviation of the current")


class MPCFault(_Strict):
    cp: str | None = Field(None, description="CP stuck at 0 rpm (e.g. cp1); null: no fault")
    time_s: float = Field(60.0, ge=0, description="time the CP stops")
    told: bool = Field(True, description="the controller is told (its model drops the CP) or not")


class MPCFaultDetection(_Strict):
    enabled: bool = Field(False, description="CUSUM per CP on the log-likelihood ratio of 'this CP gives no "
                          "force' against 'all healthy' (one-step velocity residuals); a detection re-plans "
                          "with the CP known stuck")
    threshold: float = Field(40.0, gt=0, description="CUSUM alarm level (log-likelihood ratio)")
    drift: float = Field(2.0, ge=0, description="CUSUM drift subtracted per sample")
    separation: float = Field(10.0, ge=0, description="a CP is isolated only when its statistic also leads "
                              "every other CP's by this much (the log-likelihood ratio between the two)")
    model_error_velocity_m_s: float = Field(0.01, gt=0, description="one-step model error assumed on each "
                                            "linear velocity (added to the measurement noise)")
    model_error_rate_deg_s: float = Field(0.5, gt=0, description="one-step model error assumed on each "
                                          "angular rate")


class MPCPlant(_Strict):
    perturbation: float = Field(0.10, ge=0, lt=1, description="hydrodynamic coefficients of the plant, each "
                                "times 1 + U(-p, p) (seeded)")
    cp_map: Literal["reference", "surrogate"] = Field("reference", description="plant CP forces: interpolated "
                                                      "reference blade-element map, or the controller's surrogate")


class MPCCurrent(_Strict):
    sigma_m_s: float = Field(0.0, ge=0, description="standard deviation of the first-order Gauss-Markov part "
                             "added to environment.current_m_s (horizontal)")
    time_constant_s: float = Field(60.0, gt=0, description="time constant of the Gauss-Markov part")


class MPCWaves(_Strict):
    kind: Literal["none", "regular", "jonswap"] = Field("none", description="no waves, one regular wave (height "
                                                        "hs_m, period tp_s) or a JONSWAP sea")
    hs_m: float = Field(0.0, ge=0, le=20, description="significant wave height (regular: wave height)")
    tp_s: float = Field(8.0, gt=0, le=30, description="peak period (regular: period)")
    direction_deg: float = Field(0.0, description="direction the waves travel to, clockwise from north")
    gamma: float = Field(3.3, ge=1, le=10, description="JONSWAP peak enhancement factor")
    components: int = Field(64, ge=1, le=1000, description="JONSWAP: number of frequency components")
    water_depth_m: float | None = Field(None, gt=0, description="finite water depth; null: deep water")


class MPCNoise(_Strict):
    position_m: float = Field(0.0, ge=0, description="measurement noise (standard deviation) on each position")
    attitude_deg: float = Field(0.0, ge=0, description="measurement noise on each Euler angle")
    velocity_m_s: float = Field(0.0, ge=0, description="measurement noise on each linear velocity")
    rate_deg_s: float = Field(0.0, ge=0, description="measurement noise on each angular rate")


class MPCPreviewError(_Strict):
    delay_s: float = Field(0.0, ge=0, le=30, description="the predictor is this stale: the controller is "
                           "told the sea of delay_s ago, as if it were now (the plant keeps the true sea)")
    phase_noise_deg: float = Field(0.0, ge=0, le=180, description="standard deviation of a random error on "
                                   "each predicted wave component's phase (seeded, fixed over the run)")
    amplitude_noise: float = Field(0.0, ge=0, le=2, description="standard deviation of a random relative "
                                   "error on each predicted component's amplitude (seeded, fixed)")
    confidence: bool = Field(True, description="weight the preview by its confidence: each component "
                             "scaled by the optimal linear gain of a predictor with this error, so a poor "
                             "predictor tends to no preview (docs/mpc.md)")


class MPCWaveSensor(_Strict):
    distance_m: float = Field(50.0, gt=0, le=2000, description="preview_source: sensor, the wave sensor (a "
                              "heave buoy) this far up-wave of the station along the mean wave direction")
    noise_m: float = Field(0.01, ge=0, description="standard deviation of the white noise on each elevation sample")
    window_s: float = Field(60.0, gt=0, le=600, description="length of the sliding window the components are "
                            "fitted on; the prediction zone is the lead times whose information left the "
                            "sensor inside it")
    sample_s: float = Field(0.25, gt=0, le=5, description="sensor sample interval")
    n_frequencies: int = Field(30, ge=1, le=200, description="fitted frequencies, equally spaced over the "
                               "band 0.5-3 times the configured peak frequency")
    ridge: float = Field(1e-3, ge=0, description="ridge weight of the fit, relative to the normal matrix's mean diagonal")
    confidence: bool = Field(True, description="weight each fitted component by its confidence (1 in the "
                             "prediction zone, falling to 0 half a window outside it; times the fit's R^2); false: the raw extrapolation")


class MPCTargets(_Strict):
    position_rms_m: float | None = Field(None, gt=0, description="largest accepted position error RMS after settling")
    position_max_m: float | None = Field(None, gt=0, description="largest accepted position error after settling")
    depth_rms_m: float | None = Field(None, gt=0, description="largest accepted depth error RMS after settling")
    heading_rms_deg: float | None = Field(None, gt=0, description="largest accepted heading error RMS after settling")


class MPCSection(_Strict):
    controller: Literal["nmpc", "lqr"] = Field("nmpc", description="the NMPC, or the LQR of the problem's "
                                               "`linear` section (with allocation) in the same loop")
    mode: Literal["rti", "converged"] = Field("rti", description="one Gauss-Newton SQP step per sample (real-time "
                                              "iteration), or SQP to convergence")
    max_sqp_iter: int = Field(15, ge=1, le=200, description="converged mode: SQP iterations per sample at most")
    sqp_tol: float = Field(1e-4, gt=0, description="converged mode: converged when no shooting gap exceeds "
                           "this and the full step moves no control by more than this of its scale or lowers "
                           "the cost by no more than this of it")
    horizon_intervals: int = Field(20, ge=2, le=200, description="intervals of the prediction horizon")
    sample_time_s: float = Field(0.25, gt=0, le=5, description="sample time of the controller (and the interval)")
    duration_s: float = Field(120.0, gt=0, le=300, description="length of the closed-loop run")
    settling_s: float = Field(30.0, ge=0, description="errors are reported from this time on")
    seed: int = Field(0, ge=0, description="seed of every random draw (plant, waves, current, noise)")
    hold_position_m: tuple[float, float, float] | None = Field(None,
        description="point to hold (NED, m); default: initial.position_m")
    hold_heading_deg: float = Field(0.0, description="heading to hold")
    heading: Literal["hold", "free"] = Field("hold", description="hold: hold hold_heading_deg; free: "
        "weather-optimal heading, turned to the least estimated holding power in the estimated mean load "
        "(the EKF's apparent current), the least turn among equals, starting from hold_heading_deg "
        "(docs/mpc.md, weather-optimal station keeping)")
    heading_sector_deg: tuple[float, float] | None = Field(None, description="heading: free, the allowed "
        "sector [min, max] (NED deg, clockwise from min to max); null: any heading")
    track_solution: str | None = Field(None, description="solution.json of a verified solve to track instead "
                                       "of holding a point (relative to the working directory)")
    weights: MPCWeights = Field(default_factory=MPCWeights, description="the quadratic cost")
    rate_limits: MPCRateLimits = Field(default_factory=MPCRateLimits, description="actuator rate limits")
    soft_tilt_deg: float = Field(10.0, gt=0, lt=90, description="soft limit on |roll| and |pitch|")
    slack_weight: float = Field(1e3, ge=0, description="quadratic cost of the soft-limit slack (per rad^2)")
    slack_weight_linear: float = Field(1e2, ge=0, description="linear cost of the soft-limit slack (per rad)")
    qp_solver: Literal["daqp", "qpoases", "osqp"] = Field("daqp", description="QP solver of the condensed QP")
    qp_warm_start: bool = Field(False, description="daqp: start each sample's QP from the previous one's "
        "working set, shifted by a sample (the same minimiser to DAQP's tolerances, fewer iterations; "
        "docs/speed.md, NMPC step)")
    control_blocks: list[int] | Literal["auto", "none"] = Field("auto", description="move blocking: stages over "
        "which each control move is held, summing to horizon_intervals; auto: 1, 1, 1, 2, 3, 4, 8, 16, ... "
        "(the last cut to fit); none: a move every interval")
    preview: bool = Field(False, description="feed the controller the wave velocities and accelerations "
                          "predicted over its horizon")
    preview_error: MPCPreviewError = Field(default_factory=MPCPreviewError, description="errors of the wave "
                                           "predictor behind the preview (none: a perfect predictor)")
    preview_source: Literal["oracle", "sensor"] = Field("oracle", description="what the preview is predicted "
        "from: oracle, the true sea (with preview_error); sensor, an up-wave wave sensor and linear "
        "dispersion (wave_sensor; docs/mpc.md, wave prediction from an up-wave sensor)")
    wave_sensor: MPCWaveSensor = Field(default_factory=MPCWaveSensor, description="preview_source: sensor, "
                                       "the sensor and the fit")
    estimator: MPCEstimator = Field(default_factory=MPCEstimator, description="the current estimator (EKF)")
    fault: MPCFault = Field(default_factory=MPCFault, description="a CP stuck at zero speed")
    fault_detection: MPCFaultDetection = Field(default_factory=MPCFaultDetection,
        description="detect and isolate a stuck or weak CP the controller is not told of")
    plant: MPCPlant = Field(default_factory=MPCPlant, description="how the plant differs from the model")
    current: MPCCurrent = Field(default_factory=MPCCurrent, description="slowly varying part of the current")
    waves: MPCWaves = Field(default_factory=MPCWaves, description="linear waves")
    noise: MPCNoise = Field(default_factory=MPCNoise, description="measurement noise on what the controller sees")
    targets: MPCTargets = Field(default_factory=MPCTargets, description="accepted errors, checked in summary.json")
    jit: bool = Field(True, description="compile the model Jacobian with gcc (cached on disk; falls back to "
                      "CasADi's virtual machine without a compiler)")
    sensitivities: Literal["rk4", "frozen"] = Field("rk4", description="stage sensitivities: through every RK4 "
        "stage, or from the model Jacobian at each interval's start (4th-order Taylor series of the linearised "
        "flow; gaps stay exact)")
    backend: Literal["python", "c"] = Field("python", description="python: the controller and estimator in "
        "numpy; c: both through the exported C library (`mpc export`, built with cc and cached; real-time "
        "iteration with DAQP only)")

    @field_validator("hold_position_m")
    @classmethod
    def _hold_range(cls, v):
        return v if v is None else _position(v)

    @field_validator("heading_sector_deg")
    @classmethod
    def _sector(cls, v):
        if v is None:
            return v
        if not all(math.isfinite(a) and -360.0 <= a <= 360.0 for a in v):
            raise ValueError("the sector's bounds must be finite and within -360..360 deg")
        # clockwise from min to max, read modulo 360 (so [350, 10] crosses north): equal bounds
        # modulo 360 would leave a single heading, which [0, 360] meant as "any" must not become
        if math.isclose((v[1] - v[0]) % 360.0, 0.0, abs_tol=1e-9) or math.isclose((v[1] - v[0]) % 360.0, 360.0):
            raise ValueError(f"[{v[0]:g}, {v[1]:g}] leaves a single heading (bounds equal modulo 360 deg); "
                             "null allows any heading")
        return v


class Problem(_Strict):
    name: str = Field(min_length=1, description="name of the case (default output folder runs/<command>/<name>)")
    description: str = Field("", description="free text")
    vehicle: VehicleSection = Field(description="which vehicle, and coefficient overrides")
    environment: Environment = Field(default_factory=Environment, description="ocean current")
    initial: Initial = Field(default_factory=Initial, description="initial state (or a trim)")
    controls: Controls = Field(default_factory=Controls,
        description="the control schedule that simulate flies and solve uses as its first guess")
    simulation: Simulation | None = Field(None, description="read by simulate")
    autopilot: Autopilot | None = Field(None,
        description="depth autopilot standing in for the vehicle's own controller")
    manoeuvre: Manoeuvre = Field(default_factory=Manoeuvre, description="which manoeuvre figures summaries report")
    ocp: OCPSection | None = Field(None, description="optimal-control section, read by `solve`")
    linear: LinearSection | None = Field(None, description="trim, linearisation and LQR design, read by `linearize`")
    mpc: MPCSection | None = Field(None, description="closed-loop NMPC (or LQR) run, read by `mpc`")
    paper: dict | None = Field(None, description="the paper's published figures for this case (reported beside ours)")
