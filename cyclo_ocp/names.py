"""The one table of state names: SI symbol, problem-file key, CSV column, plot label.

Every layer uses these names: the model's state vector order (Fossen's
``x = [eta; nu]``), the schema's state keys (``depth_m``, ``heading_deg``: edge units),
the trajectory CSV columns (SI, ``z_m``, ``psi_rad``) and the plot labels. Control
channels are vehicle-specific and carry the same four names in
:class:`cyclo_ocp.vehicle.model.ControlChannel`.
"""

from __future__ import annotations

from dataclasses import dataclass

from .units import DEG


@dataclass(frozen=True)
class StateName:
    """One state of the 6-DOF model.

    ``symbol`` is the SI name (Fossen's), ``si_unit`` its unit; ``key`` is the
    problem-file and summary name, in edge units (value_key * to_si = value_SI).
    """

    symbol: str
    si_unit: str
    key: str
    to_si: float
    label: str

    @property
    def column(self) -> str:
        """The trajectory CSV column (SI)."""
        return f"{self.symbol}_{self.si_unit}"


STATES = (
    StateName("x", "m", "x_m", 1.0, "north x (m)"),
    StateName("y", "m", "y_m", 1.0, "east y (m)"),
    StateName("z", "m", "depth_m", 1.0, "depth z (m)"),
    StateName("phi", "rad", "roll_deg", DEG, "roll (deg)"),
    StateName("theta", "rad", "pitch_deg", DEG, "pitch (deg)"),
    StateName("psi", "rad", "heading_deg", DEG, "heading (deg)"),
    StateName("u", "m_s", "u_m_s", 1.0, "surge u (m/s)"),
    StateName("v", "m_s", "v_m_s", 1.0, "sway v (m/s)"),
    StateName("w", "m_s", "w_m_s", 1.0, "heave w (m/s)"),
    StateName("p", "rad_s", "p_deg_s", DEG, "roll rate p (deg/s)"),
    StateName("q", "rad_s", "q_deg_s", DEG, "pitch rate q (deg/s)"),
    StateName("r", "rad_s", "r_deg_s", DEG, "yaw rate r (deg/s)"),
)

NX = len(STATES)
STATE_SYMBOLS = tuple(s.symbol for s in STATES)
STATE_KEYS = tuple(s.key for s in STATES)
STATE_INDEX = {s.key: i for i, s in enumerate(STATES)}
STATE_TO_SI = {s.key: s.to_si for s in STATES}


def state_key_dict(x) -> dict:
    """A state vector (SI) as ``{problem-file key: value in edge units}``."""
    return {s.key: float(x[i]) / s.to_si for i, s in enumerate(STATES)}
