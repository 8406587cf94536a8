"""Rotor data: the shipped rotors of ``data/propeller/rotors.yaml`` as :class:`Rotor` objects."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from . import aero

INCH = 0.0254
ROTOR_NAMES = ("uuv", "tamu_baseline", "wind_tunnel_rig", "benedict_4blade", "benedict_3blade")
_TEXT_FIELDS = ("section", "kinematics", "description", "name")

# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class Rotor:
    """Rotor geometry, kinematics, section data and numerics (SI, rad).

    Build with :func:`load_rotor`; change with ``rotor.replace(field=value)``.

    Attributes
    ----------
    name : str
    n_blades : int
    radius, chord, span : float
        Pivot radius, blade chord and span [m].
    pivot_fraction : float
        Pivot position aft of the leading edge / chord.
    rho, nu : float
        Fluid density [kg/m^3] and kinematic viscosity [m^2/s].
    kinematics : {"cycloidal", "sinusoidal"}
    amp_first, amp_second : float
        Peak pitch on the first (nose-out) / second (nose-in) half revolution [rad].
    eccentricity : float
        ``e`` of seed Eq. 2 (cycloidal only).
    lift_slope : float or None
        Section lift slope [1/rad]; ``None`` uses seed Eq. 12 with AR = span/chord.
    cd0, re_ref, re_exponent, cd2, alpha_stall, stall_width, cd_max, span_efficiency, suction_re_low, suction_re_high
        Polar parameters, see :func:`cyclo_ocp.propeller.aero.section_coefficients`.
    unsteady, added_mass : bool
        Theodorsen lag and apparent-mass force on/off.
    k_profile, k_induced : float
        Calibration factors on profile drag and on induced velocity (1 = physics).
    momentum_smoothing : float
        ``delta`` of the smooth mass-flow speed (:func:`mass_flow_speed`), in [0, 1).
    recirculation_chi : float
        Through-flow ratio below which the rotor blends from the double-multiple-
        streamtube inflow to Glauert's uniform single-disc inflow (:func:`recirculation_weight`).
    design_phase : float or None
        Published design phase [rad] (metadata only).
    n_azimuth, max_iter, tol, relax
        Numerics of the streamtube solution.
    sources : dict
        Provenance notes from rotors.yaml (not compared).
    """

    name: str
    n_blades: int
    radius: float
    chord: float
    span: float
    rho: float
    nu: float
    kinematics: str
    amp_first: float
    amp_second: float
    eccentricity: float = 0.0
    pivot_fraction: float = 0.25
    section: str = "NACA 0009"
    lift_slope: float | None = None
    cd0: float = 0.014
    re_ref: float = 1.0e5
    re_exponent: float = 0.3
    cd2: float = 1.0
    alpha_stall: float = np.radians(25.0)
    stall_width: float = np.radians(3.0)
    cd_max: float = 1.5
    span_efficiency: float | None = 0.9
    suction_re_low: float = 5.0e4
    suction_re_high: float = 1.5e5
    unsteady: bool = True
    added_mass: bool = True
    k_profile: float = 1.0
    k_induced: float = 1.0
    momentum_smoothing: float = 0.5
    recirculation_chi: float = 0.5
    design_phase: float | None = None
    n_azimuth: int = 48
    max_iter: int = 120
    tol: float = 1.0e-6
    relax: float = 0.5
    description: str = ""
    sources: dict = field(default_factory=dict, compare=False, hash=False, repr=False)

    def __post_init__(self):
        if self.n_azimuth % 4 or self.n_azimuth < 8:
            raise ValueError("n_azimuth must be a multiple of 4, >= 8")
        if self.kinematics not in ("cycloidal", "sinusoidal"):
            raise ValueError(f"unknown kinematics {self.kinematics!r}")

    def replace(self, **changes) -> "Rotor":
        """Return a copy with some fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    @property
    def diameter(self) -> float:
        """Rotor diameter d = 2R [m]."""
        return 2.0 * self.radius

    @property
    def aspect_ratio(self) -> float:
        """Blade aspect ratio span/chord."""
        return self.span / self.chord

    @property
    def cl_alpha(self) -> float:
        """Lift slope used [1/rad] (seed Eq. 12 unless given)."""
        if self.lift_slope is not None:
            return float(self.lift_slope)
        return float(aero.lift_slope_eq12(self.aspect_ratio))

    @property
    def projected_area(self) -> float:
        """Rotor projected (momentum) area 2 R b [m^2]."""
        return 2.0 * self.radius * self.span


def _convert(key: str, value: Any) -> tuple[str, Any]:
    """Strip a unit suffix and convert the value to SI."""
    if key.endswith("_in"):
        return key[:-3], None if value is None else float(value) * INCH
    if key.endswith("_deg"):
        conv = np.radians(np.asarray(value, dtype=float))
        return key[:-4], conv.tolist() if conv.ndim else float(conv)
    return key, value


def _flatten(entries: dict, fields: dict, sources: dict) -> None:
    for key, raw in entries.items():
        if key == "calibration":
            _flatten(raw, fields, sources)
            continue
        if key == "description":
            fields["description"] = raw
            continue
        value, src = (raw.get("value"), raw.get("source", "")) if isinstance(raw, dict) else (raw, "")
        if isinstance(value, str) and key not in _TEXT_FIELDS:
            value = float(value)                     # PyYAML reads "1e5" as text
        name, value = _convert(key, value)
        fields[name] = value
        sources[name] = src


@lru_cache(maxsize=None)
def _rotor_table() -> dict:
    import yaml  # local import: keep module import cheap

    text = resources.files("cyclo_ocp").joinpath("data/propeller/rotors.yaml").read_text()
    return yaml.safe_load(text)


def load_rotor(name: str) -> Rotor:
    """Load a rotor from ``cyclo_ocp/data/propeller/rotors.yaml``.

    Parameters
    ----------
    name : str
        One of ``"uuv"`` (seed Table 5), ``"tamu_baseline"`` (Table 4),
        ``"wind_tunnel_rig"`` (Table 1), ``"benedict_4blade"``, ``"benedict_3blade"``.

    Returns
    -------
    Rotor
    """
    table = _rotor_table()
    if name not in table["rotors"]:
        raise KeyError(f"unknown rotor {name!r}; known: {sorted(table['rotors'])}")
    fields: dict = {"name": name}
    sources: dict = {}
    _flatten(table["defaults"], fields, sources)
    _flatten(table["rotors"][name], fields, sources)
    amps = fields.pop("pitch_amplitude")
    fields["amp_first"], fields["amp_second"] = float(amps[0]), float(amps[1])
    fields["n_blades"] = int(fields["n_blades"])
    fields["n_azimuth"] = int(fields["n_azimuth"])
    fields["max_iter"] = int(fields["max_iter"])
    fields.setdefault("eccentricity", 0.0)
    return Rotor(sources=sources, **fields)
