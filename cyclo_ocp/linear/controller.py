"""The LQR (with allocation) as a controller object: the interface other controllers share.

    ctrl = LQRController(...)                      # or cyclo_ocp.linear.problem.controller_from_problem
    ref = ctrl.reference(position=(0, 0, 5), heading=0.0)
    u = ctrl.control(t, x_hat, ref)                # every channel in SI, once per sample_time_s

Each call: dx = x_hat - reference on the regulated states (angles wrapped to +-pi),
the integral states advanced by the time since the previous call, the LQR's channel
command du = -K [dx; xi] turned into the body wrench it asks for, tau_d = G du, and
that wrench allocated within limits (:mod:`cyclo_ocp.linear.allocation`); the result
is u_trim + du_allocated. The wrench the allocation could not deliver is kept in
``last_undelivered``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..names import STATE_INDEX
from ..vehicle.model import VehicleModel
from .allocation import Allocator
from .lqr import LQRDesign

ANGLES = [STATE_INDEX[k] for k in ("roll_deg", "pitch_deg", "heading_deg")]


def state_error(x: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """x - reference (12, SI) with the Euler-angle errors wrapped to [-pi, pi)."""
    e = np.asarray(x, float) - np.asarray(reference, float)
    e[ANGLES] = np.mod(e[ANGLES] + np.pi, 2 * np.pi) - np.pi
    return e


@dataclass
class LQRController:
    """LQR or LQI state feedback about a trim, with thrust allocation.

    Attributes
    ----------
    model : the vehicle
    x_trim, u_trim : the trim (SI)
    design : the gain (continuous or discrete, see :class:`~cyclo_ocp.linear.lqr.LQRDesign`)
    allocator : wrench-to-channel allocation about the trim
    sample_time_s : the period at which :meth:`control` is meant to be called (s); for a
        continuous design, the period the sampled loop is flown at
    integral_limit : |xi| clamp per integral state (SI: state unit x s), against wind-up

    Methods
    -------
    control(t, x_hat, reference) -> np.ndarray
        ``t`` time (s), ``x_hat`` the estimated state (12, SI, order of
        :mod:`cyclo_ocp.names`), ``reference`` the desired state (12, SI; states not
        regulated are ignored). Returns the vehicle's full SI control vector
        (``model.channels`` order: planes in rad, rotor speeds in rad/s, CP phases in rad).
    reference(position, heading) -> np.ndarray
        the trim state moved to ``position`` (NED, m) and ``heading`` (rad).
    reset()
        zero the integral states (before a new run).
    """

    model: VehicleModel
    x_trim: np.ndarray
    u_trim: np.ndarray
    design: LQRDesign
    allocator: Allocator
    sample_time_s: float
    integral_limit: np.ndarray
    xi: np.ndarray = field(init=False)
    last_undelivered: np.ndarray = field(init=False)
    _t_last: float | None = field(init=False, default=None)

    def __post_init__(self):
        self.reset()

    def reset(self) -> None:
        self.xi = np.zeros(len(self.design.integral))
        self.last_undelivered = np.zeros(6)
        self._t_last = None

    def reference(self, position=None, heading: float | None = None) -> np.ndarray:
        ref = np.array(self.x_trim, float)
        if position is not None:
            ref[0:3] = position
        if heading is not None:
            ref[5] = heading
        return ref

    def channel_command(self, x_hat: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """The LQR's own channel deviations -K [dx; xi] (all channels, SI), before allocation."""
        e = state_error(x_hat, reference)
        z = np.concatenate([e[self.design.states], self.xi])
        du = np.zeros(self.model.nu)
        du[self.design.inputs] = -self.design.K @ z
        return du

    def control(self, t: float, x_hat: np.ndarray, reference: np.ndarray) -> np.ndarray:
        """Full SI control vector at time ``t`` (s) for state ``x_hat`` and ``reference`` (12, SI)."""
        if self.design.integral:
            dt = 0.0 if self._t_last is None else max(float(t) - self._t_last, 0.0)
            e = state_error(x_hat, reference)[self.design.integral]
            self.xi = np.clip(self.xi + dt * e, -self.integral_limit, self.integral_limit)
        self._t_last = float(t)
        du = self.channel_command(x_hat, reference)
        alloc = self.allocator.allocate(self.allocator.G @ du)
        self.last_undelivered = alloc.undelivered
        return self.u_trim + alloc.du
