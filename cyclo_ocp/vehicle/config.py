"""Vehicle configuration files: typed schema, inheritance and derived geometry.

Configurations are data (``cyclo_ocp/data/vehicles/*.yaml``), never code. Every number
carries its ``source``; a file may ``extends:`` another and restate only what differs
(mappings merge key by key, lists are replaced whole).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator

VEHICLE_DIR = Path(__file__).resolve().parent.parent / "data" / "vehicles"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SFloat(_Strict):
    value: float
    source: str = Field(min_length=1)


class SPositive(_Strict):
    value: float = Field(gt=0)
    source: str = Field(min_length=1)


class SNonNegative(_Strict):
    value: float = Field(ge=0)
    source: str = Field(min_length=1)


class SFraction(_Strict):
    value: float = Field(ge=0, le=1)
    source: str = Field(min_length=1)


class SAngleLimit(_Strict):
    value: float = Field(gt=0, le=90)
    source: str = Field(min_length=1)


class SVec3(_Strict):
    value: tuple[float, float, float]
    source: str = Field(min_length=1)


class SPosVec3(_Strict):
    value: tuple[float, float, float]
    source: str = Field(min_length=1)

    @field_validator("value")
    @classmethod
    def _positive(cls, v):
        if min(v) <= 0:
            raise ValueError("every component must be positive")
        return v


class SInt(_Strict):
    value: int = Field(ge=1)
    source: str = Field(min_length=1)


class Fluid(_Strict):
    density_kg_m3: SPositive
    gravity_m_s2: SPositive


class Mass(_Strict):
    wet_mass_kg: SPositive
    displacement_kg: SPositive
    cg_m: SVec3
    radius_of_gyration_m: SPosVec3


class Hull(_Strict):
    length_m: SPositive
    diameter_m: SPositive
    nose_length_m: SPositive
    tail_length_m: SPositive
    tail_end_diameter_m: SNonNegative
    drag_coefficient: SPositive
    drag_reference_area_m2: SPositive
    crossflow_drag_coefficient: SPositive
    lift_coefficient_slope: SNonNegative
    lift_centre_fraction: SFraction
    strips: SInt
    roll_damping_ratio: SNonNegative
    pitch_damping_ratio: SNonNegative


class FinDefaults(_Strict):
    span_m: SPositive
    chord_m: SPositive
    effective_aspect_ratio: SPositive
    stall_angle_deg: SAngleLimit
    cd0: SNonNegative
    oswald: SPositive
    cd90: SNonNegative
    deflection_effectiveness: SPositive


class FinSpec(_Strict):
    name: str
    channel: Literal["rudder", "elevator", "dive_plane"]
    position_m: tuple[float, float, float]
    normal: tuple[float, float, float]

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v):
        n = np.asarray(v, dtype=float)
        if abs(np.linalg.norm(n) - 1.0) > 1e-9 or abs(n[0]) > 1e-9:
            raise ValueError("fin normal must be a unit vector perpendicular to body x")
        return v


class Screw(_Strict):
    diameter_m: SPositive
    position_m: SVec3
    wake_fraction: SFraction
    thrust_deduction: SFraction
    kt0: SPositive
    j_t0: SPositive
    kq0: SPositive
    j_q0: SPositive
    torque_factor: SFraction


class CPSpec(_Strict):
    name: str
    position_m: tuple[float, float, float]
    spin: Literal[1, -1]


class ControlLimits(_Strict):
    rudder_limit_deg: SAngleLimit
    elevator_limit_deg: SAngleLimit
    dive_plane_limit_deg: SAngleLimit
    screw_limit_rpm: SPositive
    cp_limit_rpm: SPositive


# Bounds of the CP-model scale factors: a sensitivity study's range (the CP model misses
# Benedict's measured hover thrust by -42 / -29 %, docs/studies.md), not a vehicle's.
CP_SCALE_RANGE = (0.3, 3.0)


class CPModelScale(_Strict):
    """Factors on the CP model's mean force and shaft power (1.0: the model as fitted)."""

    thrust: float = Field(1.0, ge=CP_SCALE_RANGE[0], le=CP_SCALE_RANGE[1])
    power: float = Field(1.0, ge=CP_SCALE_RANGE[0], le=CP_SCALE_RANGE[1])


class VehicleConfig(_Strict):
    name: str
    description: str = ""
    fluid: Fluid
    mass: Mass
    hull: Hull
    fin_defaults: FinDefaults
    fins: list[FinSpec] = []
    fin_positions_source: str = ""
    screw: Screw | None = None
    cps: list[CPSpec] = []
    cp_positions_source: str = ""
    controls: ControlLimits
    # set from the problem file (vehicle.cp_thrust_scale, vehicle.cp_power_scale); the shipped files leave it out
    cp_scale: CPModelScale = CPModelScale()


class VehicleConfigError(ValueError):
    """A vehicle file or override is malformed; ``key`` names the offending entry."""

    def __init__(self, message: str, key: str = ""):
        super().__init__(message)
        self.key = key


def _deep_merge(base: dict, update: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in update.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict) and "value" not in v:
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def vehicle_path(name_or_path: str) -> Path:
    """Resolve a shipped vehicle name (``explorer_cp``) or a path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        return p
    return VEHICLE_DIR / f"{name_or_path}.yaml"


def load_raw(name_or_path: str, _seen: tuple = ()) -> dict:
    """Read a vehicle file and resolve ``extends`` (mapping merge, lists replaced)."""
    path = vehicle_path(name_or_path)
    if not path.is_file():
        raise VehicleConfigError(f"unknown vehicle '{name_or_path}' (no file {path})", "vehicle")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict):
        raise VehicleConfigError(f"vehicle file {path} is not a mapping", "vehicle")
    parent = data.pop("extends", None)
    if parent:
        if parent in _seen:
            raise VehicleConfigError(f"circular 'extends' in {path}", "extends")
        data = _deep_merge(load_raw(parent, _seen + (parent,)), data)
    return data


def apply_overrides(raw: dict, overrides: dict) -> dict:
    """Set ``section.key`` values (the ``value`` of a sourced entry) from a flat mapping."""
    raw = copy.deepcopy(raw)
    for dotted, val in overrides.items():
        node = raw
        parts = dotted.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise VehicleConfigError(f"no vehicle entry '{dotted}'", dotted)
            node = node[part]
        leaf = node.get(parts[-1])
        if not isinstance(leaf, dict) or "value" not in leaf:
            raise VehicleConfigError(f"no vehicle entry '{dotted}'", dotted)
        leaf["value"] = val
        leaf["source"] = f"override in the problem file (was: {leaf.get('source', '')})"
    return raw


def load_vehicle_config(name_or_path: str, overrides: dict | None = None,
                        neutral_buoyancy: bool = False) -> VehicleConfig:
    """Load, merge, override and validate a vehicle configuration.

    Parameters
    ----------
    name_or_path : shipped name (``explorer_sp``, ``explorer_cp``) or YAML path
    overrides : {"section.key": value}, e.g. {"hull.crossflow_drag_coefficient": 0.9}
    neutral_buoyancy : set the displacement equal to the wet mass (seed section 4.1)
    """
    from pydantic import ValidationError

    raw = load_raw(name_or_path)
    if neutral_buoyancy:
        raw = apply_overrides(raw, {"mass.displacement_kg": raw["mass"]["wet_mass_kg"]["value"]})
    if overrides:
        raw = apply_overrides(raw, overrides)
    try:
        return VehicleConfig.model_validate(raw)
    except ValidationError as exc:
        err = exc.errors()[0]
        key = ".".join(str(p) for p in err["loc"] if p != "value")
        raise VehicleConfigError(f"{err['msg']}", key) from None


def hull_profile(hull: Hull, n: int = 2001):
    """Diameter D(x) along the hull from the nose: elliptical nose, parallel body, parabolic tail.

    Returns
    -------
    (x_from_nose, diameter) : arrays (m)
    """
    L, D0 = hull.length_m.value, hull.diameter_m.value
    ln, lt, De = hull.nose_length_m.value, hull.tail_length_m.value, hull.tail_end_diameter_m.value
    x = np.linspace(0.0, L, n)
    D = np.full_like(x, D0)
    nose = x < ln
    D[nose] = D0 * np.sqrt(np.clip(1.0 - ((ln - x[nose]) / ln) ** 2, 0.0, 1.0))
    tail = x > L - lt
    xi = (x[tail] - (L - lt)) / lt
    D[tail] = De + (D0 - De) * (1.0 - xi**2)
    return x, D


def hull_centroid_from_nose(hull: Hull) -> float:
    """Centroid of the hull's volume, i.e. the CB of the bare hull, measured from the nose (m)."""
    x, D = hull_profile(hull)
    area = math.pi * D**2 / 4.0
    return float(np.trapezoid(area * x, x) / np.trapezoid(area, x))


def hull_strips(hull: Hull):
    """Strip centres (body x from the CB), mean diameters and lengths for crossflow drag."""
    n = hull.strips.value
    x, D = hull_profile(hull)
    x_cb = hull_centroid_from_nose(hull)
    edges = np.linspace(0.0, hull.length_m.value, n + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    diam = np.array([np.mean(D[(x >= a) & (x <= b)]) for a, b in zip(edges[:-1], edges[1:])])
    return x_cb - centres, diam, np.diff(edges)
