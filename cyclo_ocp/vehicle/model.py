"""The 6-DOF vehicle model assembled in CasADi SX (seed Eq. 7; Fossen 2021 Eq. 8.1).

    M nu_dot + C_RB(nu) nu + C_A(nu_r) nu_r + D(nu_r) nu_r + g(eta) = tau(nu_r, u)
    eta_dot = J(eta) nu

State x = [x, y, z, phi, theta, psi, u, v, w, p, q, r] (NED position of the CB, zyx Euler
angles, body velocities). Parameter p = ocean current in NED (m/s, constant and
irrotational, so nu_r = nu - [R^T v_c; 0] and M_A nu_c_dot is added back; Fossen 2021
Sec. 10.3). Controls are the vehicle's channels in SI (see ``ControlChannel``).

The CasADi functions are built once per configuration and cached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Callable

import casadi as ca
import numpy as np

from ..names import NX
from ..physics import added_mass, cycloidal, fins, frames, hull, hydrostatics, rigid_body, screw
from ..units import DEG, RPM
from .config import VehicleConfig, hull_strips, load_vehicle_config

SPEED_EPS = 0.01      # m/s: smoothing of |.| in drag terms, far below any speed of interest
SCREW_EPS_REV = 1e-3  # rev/s: smoothing of |n|; a stopped screw then drags 2 % of the hull drag at most



@dataclass(frozen=True)
class ControlChannel:
    """One control input: SI name, problem-file key, conversion and bounds.

    ``key`` is the name used at the edges (``rudder_deg``, ``cp1_rpm``); ``to_si`` multiplies
    a problem-file value to give the SI value (rad, rad/s). Bounds are SI.
    """

    name: str
    key: str
    to_si: float
    lower: float
    upper: float
    unit: str


@dataclass(frozen=True)
class FinParams:
    name: str
    channel: str
    position: tuple
    normal: tuple
    area: float
    cl_alpha: float
    alpha_stall: float
    cd0: float
    aspect_ratio: float
    oswald: float
    cd90: float
    effectiveness: float


@dataclass(frozen=True)
class ScrewParams:
    diameter: float
    position: tuple
    wake_fraction: float
    thrust_deduction: float
    kt0: float
    j_t0: float
    kq0: float
    j_q0: float
    torque_factor: float


@dataclass(frozen=True)
class CPParams:
    name: str
    position: tuple
    spin: int
    thrust_scale: float = 1.0   # factor on the force map's (fx, fz): a sensitivity study's knob
    power_scale: float = 1.0    # factor on its shaft power (and so on the reaction torque)


@dataclass(eq=False)  # hashed by identity: caches of derived CasADi functions key on it
class VehicleModel:
    """A built vehicle: inertia, channels and the CasADi functions.

    Attributes
    ----------
    f : casadi.Function (x[12], u[nu], p[3]) -> xdot[12]
    loads : casadi.Function (x, u, p) -> (tau_total[6], power[n_propulsors])
    power_names : names of the propulsors whose shaft power ``loads`` returns
    """

    config: VehicleConfig
    channels: list[ControlChannel]
    mass_matrix: np.ndarray
    rigid_body_mass: np.ndarray
    added_mass: np.ndarray
    weight: float
    buoyancy: float
    r_g: tuple
    fins: list[FinParams]
    screw: ScrewParams | None
    cps: list[CPParams]
    power_names: list[str]
    f: ca.Function = field(repr=False)
    loads: ca.Function = field(repr=False)
    hydro: ca.Function = field(repr=False)
    applied: ca.Function | None = field(default=None, repr=False)

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def nu(self) -> int:
        return len(self.channels)

    def channel_index(self, name: str) -> int:
        for i, c in enumerate(self.channels):
            if c.name == name or c.key == name:
                return i
        raise KeyError(name)

    def control_vector(self, **si_values) -> np.ndarray:
        """Controls in SI by channel name; unnamed channels are zero."""
        u = np.zeros(self.nu)
        for k, v in si_values.items():
            u[self.channel_index(k)] = v
        return u

    def lower_bounds(self) -> np.ndarray:
        return np.array([c.lower for c in self.channels])

    def upper_bounds(self) -> np.ndarray:
        return np.array([c.upper for c in self.channels])

    def xdot(self, x, u, current=(0.0, 0.0, 0.0)) -> np.ndarray:
        return np.array(self.f(x, u, current)).ravel()

    def kinetic_energy(self, x) -> float:
        nu = np.asarray(x, dtype=float)[6:12]
        return 0.5 * float(nu @ self.mass_matrix @ nu)

    def potential_energy(self, x) -> float:
        return float(hydrostatics.hydrostatic_potential(ca.DM(np.asarray(x[:6], float)), self.weight,
                                                        self.buoyancy, self.r_g))


def _fin_params(cfg: VehicleConfig) -> list[FinParams]:
    fd = cfg.fin_defaults
    ar = fd.effective_aspect_ratio.value
    out = []
    for spec in cfg.fins:
        out.append(FinParams(
            name=spec.name, channel=spec.channel, position=spec.position_m, normal=spec.normal,
            area=fd.span_m.value * fd.chord_m.value,
            cl_alpha=fins.lift_slope(ar),
            alpha_stall=fd.stall_angle_deg.value * DEG,
            cd0=fd.cd0.value, aspect_ratio=ar, oswald=fd.oswald.value, cd90=fd.cd90.value,
            effectiveness=fd.deflection_effectiveness.value))
    return out


def _channels(cfg: VehicleConfig) -> list[ControlChannel]:
    lim = cfg.controls
    limits = {"rudder": lim.rudder_limit_deg.value, "elevator": lim.elevator_limit_deg.value,
              "dive_plane": lim.dive_plane_limit_deg.value}
    present = {f.channel for f in cfg.fins}
    chans = [ControlChannel(n, f"{n}_deg", DEG, -limits[n] * DEG, limits[n] * DEG, "rad")
             for n in ("rudder", "elevator", "dive_plane") if n in present]
    if cfg.screw is not None:
        top = lim.screw_limit_rpm.value * RPM
        chans.append(ControlChannel("screw", "screw_rpm", RPM, -top, top, "rad_s"))
    top = lim.cp_limit_rpm.value * RPM
    for cp in cfg.cps:
        chans.append(ControlChannel(f"{cp.name}_speed", f"{cp.name}_rpm", RPM, -top, top, "rad_s"))
        chans.append(ControlChannel(f"{cp.name}_phase", f"{cp.name}_phase_deg", DEG, -math.inf, math.inf, "rad"))
    return chans


def _default_force_map() -> Callable:
    """The shipped surrogate, wired in with structured derivatives.

    ``casadi_eval_structured`` gives the same values as ``casadi_eval`` but routes CasADi's
    AD through the surrogate's three inputs (u, wp, wq) and an explicit Jacobian/Hessian
    of G, so the model's Jacobian and Hessian no longer differentiate the expanded
    terms once per direction (``docs/speed.md``). Pass ``force_map=load_surrogate().casadi_eval``
    to :func:`build_model` for the plain expression.
    """
    from ..propeller.surrogate import load_surrogate  # imported lazily: only CP vehicles need it

    return load_surrogate().casadi_eval_structured


def build_model(cfg: VehicleConfig, force_map: Callable | None = None) -> VehicleModel:
    """Assemble the CasADi model of a configuration.

    Parameters
    ----------
    cfg : validated vehicle configuration
    force_map : CP force map ``(omega, phase, vx, vz) -> (fx, fz, power)`` in rotor axes;
        defaults to the shipped surrogate when the vehicle has CPs
    """
    rho = cfg.fluid.density_kg_m3.value
    g = cfg.fluid.gravity_m_s2.value
    m = cfg.mass.wet_mass_kg.value
    r_g = cfg.mass.cg_m.value
    k = np.asarray(cfg.mass.radius_of_gyration_m.value)
    M_rb = rigid_body.rigid_body_mass_matrix(m, r_g, np.diag(m * k**2))
    L, D = cfg.hull.length_m.value, cfg.hull.diameter_m.value
    M_a = added_mass.spheroid_added_mass(L, D, cfg.mass.displacement_kg.value)
    fin_list = _fin_params(cfg)
    fd = cfg.fin_defaults
    for fin in fin_list:
        M_a = M_a + added_mass.fin_added_mass(rho, fd.chord_m.value, fd.span_m.value, fin.position, fin.normal)
    M = M_rb + M_a
    W, B = m * g, cfg.mass.displacement_kg.value * g

    # Linear roll/pitch damping as damping ratios of the hydrostatic modes (W z_g stiffness).
    stiff = max(W * r_g[2], 1e-9)
    d_lin = [0.0, 0.0, 0.0,
             2 * cfg.hull.roll_damping_ratio.value * math.sqrt(M[3, 3] * stiff),
             2 * cfg.hull.pitch_damping_ratio.value * math.sqrt(M[4, 4] * stiff), 0.0]
    strip_x, strip_d, strip_dx = hull_strips(cfg.hull)
    # Table 2's Cd covers hull and control planes together: the fins carry their own
    # profile drag here, so the hull keeps the remainder.
    s_ref = cfg.hull.drag_reference_area_m2.value
    cd_hull = cfg.hull.drag_coefficient.value - sum(f.cd0 * f.area for f in fin_list) / s_ref
    x_cp = -cfg.hull.lift_centre_fraction.value * L

    sc = None
    if cfg.screw is not None:
        s = cfg.screw
        sc = ScrewParams(s.diameter_m.value, s.position_m.value, s.wake_fraction.value,
                         s.thrust_deduction.value, s.kt0.value, s.j_t0.value, s.kq0.value,
                         s.j_q0.value, s.torque_factor.value)
    cps = [CPParams(c.name, c.position_m, c.spin, cfg.cp_scale.thrust, cfg.cp_scale.power) for c in cfg.cps]
    if cps and force_map is None:
        force_map = _default_force_map()
    channels = _channels(cfg)

    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", len(channels))
    cur = ca.SX.sym("current", 3)
    eta, nu = x[0:6], x[6:12]
    R = frames.rotation_body_to_ned(eta[3], eta[4], eta[5])
    nu_c = ca.vertcat(R.T @ cur, 0, 0, 0)
    nu_r = nu - nu_c
    idx = {c.name: i for i, c in enumerate(channels)}

    tau_hull = (hull.axial_drag(nu_r, rho, cd_hull, s_ref, SPEED_EPS)
                + hull.crossflow_drag(nu_r, rho, cfg.hull.crossflow_drag_coefficient.value,
                                      strip_x, strip_d, strip_dx, SPEED_EPS)
                + hull.hull_lift(nu_r, rho, D, cfg.hull.lift_coefficient_slope.value, x_cp)
                + hull.linear_damping(nu_r, d_lin))
    tau_fins = ca.DM.zeros(6)
    for fin in fin_list:
        # the commanded cruciform deflection maps to an effective one (Issac 2011's X-tail model)
        tau_fins = tau_fins + fins.fin_load(nu_r, fin.effectiveness * u[idx[fin.channel]], fin, rho, SPEED_EPS)
    tau_prop = ca.DM.zeros(6)
    powers, power_names = [], []
    if sc is not None:
        t_s, p_s = screw.screw_load(nu_r, u[idx["screw"]], sc, rho, SCREW_EPS_REV)
        tau_prop = tau_prop + t_s
        powers.append(p_s)
        power_names.append("screw")
    for cp in cps:
        t_c, p_c = cycloidal.cp_load(nu_r, u[idx[f"{cp.name}_speed"]], u[idx[f"{cp.name}_phase"]], cp, force_map)
        tau_prop = tau_prop + t_c
        powers.append(p_c)
        power_names.append(cp.name)
    tau = tau_hull + tau_fins + tau_prop

    Mdm = ca.DM(M)
    nu_c_dot = ca.vertcat(-ca.cross(nu[3:6], nu_c[0:3]), 0, 0, 0)
    rhs = (tau - rigid_body.coriolis_from_mass(ca.DM(M_rb), nu) @ nu
           - rigid_body.coriolis_from_mass(ca.DM(M_a), nu_r) @ nu_r
           - hydrostatics.restoring_forces(eta, W, B, r_g)
           + ca.DM(M_a) @ nu_c_dot)
    nu_dot = ca.solve(Mdm, rhs)  # M is constant: CasADi folds the solve into the expression
    xdot = ca.vertcat(frames.eta_dot(eta, nu), nu_dot)
    f = ca.Function("f", [x, u, cur], [xdot], ["x", "u", "current"], ["xdot"])
    power_vec = ca.vertcat(*powers) if powers else ca.SX.zeros(0)
    loads = ca.Function("loads", [x, u, cur], [tau, power_vec], ["x", "u", "current"], ["tau", "power"])
    hydro = ca.Function("hydro", [x, u, cur], [tau_hull, tau_fins, tau_prop],
                        ["x", "u", "current"], ["hull", "fins", "propulsors"])
    return VehicleModel(cfg, channels, M, M_rb, M_a, W, B, tuple(r_g), fin_list, sc, cps,
                        power_names, f, loads, hydro)


@lru_cache(maxsize=32)
def _cached(cfg_json: str) -> VehicleModel:
    return build_model(VehicleConfig.model_validate_json(cfg_json))


def get_model(name: str, overrides: tuple = (), neutral_buoyancy: bool = False) -> VehicleModel:
    """Load and build a shipped (or file) vehicle, built once per distinct configuration."""
    cfg = load_vehicle_config(name, dict(overrides), neutral_buoyancy)
    return _cached(cfg.model_dump_json())


def model_for(cfg: VehicleConfig) -> VehicleModel:
    """Cached build of an already-validated configuration."""
    return _cached(cfg.model_dump_json())
