"""The plant the closed loop flies: not the controller's model.

* CP forces from the reference blade-element model through a dense interpolant of its map
  (:mod:`cyclo_ocp.nmpc.reference_map`), not the controller's polynomial surrogate;
* hydrodynamic coefficients perturbed (each multiplied by 1 + U(-p, p), seeded);
* the water's velocity (current plus the wave orbital velocity at the vehicle's position)
  entering as relative velocity, and its acceleration as the Froude-Krylov plus added-mass
  force (:func:`cyclo_ocp.nmpc.prediction.wave_force_body`);
* integrated over each sample with adaptive CVODES (BDF), controls held (zero-order hold).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..names import NX
from ..vehicle.config import load_vehicle_config
from ..vehicle.model import VehicleModel, build_model
from .prediction import wave_force_body
from .reference_map import reference_force_map
from .waves import WaveField

# hydrodynamic coefficients the plant perturbs (vehicle-file keys)
PERTURBED = ("hull.drag_coefficient", "hull.crossflow_drag_coefficient", "hull.lift_coefficient_slope",
             "hull.roll_damping_ratio", "hull.pitch_damping_ratio", "fin_defaults.cd0")


@dataclass(frozen=True)
class PlantSettings:
    """How the plant differs from the controller's model and how it is integrated."""

    perturbation: float = 0.10         # relative half-width of the coefficient perturbation
    cp_map: str = "reference"          # "reference" (interpolated blade-element map) or "surrogate"
    rtol: float = 1e-6
    atol: float = 1e-8
    seed: int = 0


def _get(cfg, dotted: str) -> float:
    node = cfg
    for part in dotted.split("."):
        node = getattr(node, part)
    return float(node.value)


@dataclass(eq=False)
class Plant:
    vehicle: VehicleModel                 # the perturbed vehicle (its own CasADi model)
    settings: PlantSettings
    dt: float
    factors: dict = field(default_factory=dict)
    integrator: ca.Function = field(default=None, repr=False)
    kinematics: ca.Function = field(default=None, repr=False)

    def step(self, x: np.ndarray, u: np.ndarray, current: np.ndarray, t0: float) -> np.ndarray:
        """Integrate one sample from ``x`` at time ``t0`` with controls ``u`` (vehicle channels)."""
        res = self.integrator(x0=x, p=np.concatenate([u, current, [t0]]))
        return np.array(res["xf"]).ravel()

    def power(self, x, u, current) -> np.ndarray:
        _, P = self.vehicle.loads(x, u, current)
        return np.array(P).ravel()


def build_plant(nominal: VehicleModel, waves: WaveField, dt: float, settings: PlantSettings = PlantSettings(),
                overrides: dict | None = None, neutral_buoyancy: bool = False) -> Plant:
    """The perturbed plant of ``nominal`` (its vehicle file, ``overrides`` as in the problem)."""
    rng = np.random.default_rng(settings.seed)
    cfg0 = nominal.config
    factors = {k: float(1.0 + settings.perturbation * rng.uniform(-1.0, 1.0)) for k in PERTURBED}
    over = dict(overrides or {})
    for k, fac in factors.items():
        over[k] = _get(cfg0, k) * fac
    name = cfg0.name
    cfg = load_vehicle_config(name, over, neutral_buoyancy)
    # keep the nominal mass properties (the problem's buoyancy choice is already in cfg0)
    # and the problem's CP-model scale factors (the plant's CPs are scaled as the controller's)
    cfg = cfg.model_copy(update={"mass": cfg0.mass, "cp_scale": cfg0.cp_scale})
    fmap = None
    if nominal.cps and settings.cp_map == "reference":
        fmap = reference_force_map()
    veh = build_model(cfg, force_map=fmap)
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", veh.nu)
    cur = ca.SX.sym("current", 3)
    t0 = ca.SX.sym("t0")
    tau = ca.SX.sym("tau")
    v_w, a_w = waves.casadi_kinematics(x[0:3], t0 + tau)
    rho_v = veh.buoyancy / veh.config.fluid.gravity_m_s2.value
    xdot = veh.f(x, u, cur + v_w) + ca.vertcat(
        ca.DM.zeros(6, 1), ca.solve(ca.DM(veh.mass_matrix), wave_force_body(veh.added_mass, rho_v, x, a_w)))
    dae = {"x": x, "p": ca.vertcat(u, cur, t0), "t": tau, "ode": xdot}
    integ = ca.integrator("plant", "cvodes", dae, 0.0, dt,
                          {"reltol": settings.rtol, "abstol": settings.atol, "max_num_steps": 20000})
    pos = ca.SX.sym("pos", 3)
    tt = ca.SX.sym("t")
    vk, ak = waves.casadi_kinematics(pos, tt)
    kin = ca.Function("wave_kin", [pos, tt], [vk, ak])
    return Plant(veh, settings, dt, factors, integ, kin)
