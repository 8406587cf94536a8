"""A depth-keeping autopilot for replays of the sea trials.

The Explorer flew its trials under its own autopilot (seed section 3.2): the plane
deflections behind Table 3 were chosen in closed loop, and the hull, like most AUVs,
is statically unstable in pitch (the Munk moment outweighs the tail). A replay with
no pitch control therefore pitches away; this cascaded law stands in for the vehicle's
controller: commanded pitch from the depth error, then a PD on pitch to the elevator
(and dive planes), all saturated smoothly so the closed loop stays differentiable.

    theta_cmd = theta_trim - theta_max tanh(k_z (z_ref - z) / theta_max)
    delta     = delta_max tanh((k_theta (theta_cmd - theta) - k_q q) / delta_max)

Positive elevator pitches the nose up (the vehicle files' convention); deeper than the
reference (z > z_ref) commands nose up.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from ..units import DEG
from .model import VehicleModel


@dataclass(frozen=True)
class AutopilotSettings:
    """Gains and limits of the depth autopilot (edge units as named)."""

    depth_m: float
    channels: tuple[str, ...] = ("elevator_deg",)
    k_depth_deg_per_m: float = 5.0
    max_pitch_deg: float = 15.0
    k_pitch: float = 3.0           # plane rad per rad of pitch error
    k_pitch_rate_s: float = 3.0    # plane rad per rad/s of pitch rate
    pitch_trim_rad: float = 0.0    # the trim's pitch, about which the law acts


def depth_autopilot_law(x, settings, delta_max: float):
    """Symbolic elevator command (rad) of the depth autopilot for state ``x``."""
    z, theta, q = x[2], x[4], x[10]
    th_max = settings.max_pitch_deg * DEG
    theta_cmd = settings.pitch_trim_rad - th_max * ca.tanh(
        settings.k_depth_deg_per_m * DEG * (settings.depth_m - z) / th_max)
    raw = settings.k_pitch * (theta_cmd - theta) - settings.k_pitch_rate_s * q
    return delta_max * ca.tanh(raw / delta_max)


@lru_cache(maxsize=32)
def closed_loop(model: VehicleModel, settings: AutopilotSettings) -> VehicleModel:
    """Cached :func:`build_closed_loop` (calibration loops fly the same problem many times)."""
    return build_closed_loop(model, settings)


def build_closed_loop(model: VehicleModel, settings: AutopilotSettings) -> VehicleModel:
    """The model with the autopilot adding to its plane channels.

    Returns a copy whose ``f`` and ``loads`` take the feed-forward controls and whose
    ``applied(x, u)`` gives the deflections actually applied (recorded in trajectories).
    """
    x = ca.SX.sym("x", 12)
    u = ca.SX.sym("u", model.nu)
    cur = ca.SX.sym("c", 3)
    u_cl = u
    for key in settings.channels:
        j = model.channel_index(key)
        ch = model.channels[j]
        cmd = depth_autopilot_law(x, settings, ch.upper)
        total = u[j] + cmd
        # keep the sum inside the plane's limit, smoothly
        u_cl = ca.vertcat(u_cl[:j], ch.upper * ca.tanh(total / ch.upper), u_cl[j + 1:])
    f_cl = ca.Function("f_cl", [x, u, cur], [model.f(x, u_cl, cur)], ["x", "u", "current"], ["xdot"])
    tau, power = model.loads(x, u_cl, cur)
    loads_cl = ca.Function("loads_cl", [x, u, cur], [tau, power], ["x", "u", "current"], ["tau", "power"])
    applied = ca.Function("u_cl", [x, u], [u_cl], ["x", "u"], ["u_applied"])
    return dataclasses.replace(model, f=f_cl, loads=loads_cl, applied=applied)
