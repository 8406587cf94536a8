"""Thrust allocation: a demanded body wrench turned into channel settings within limits.

About a trim (x*, u*), the wrench the actuators exert changes as
delta tau = G delta u with G = d tau / d u (the effectiveness matrix; for a CP the
rotor-speed column moves its force along its line of action, as 2 F / omega, and the
phase column turns it, as F per radian). The allocation solves the bounded, weighted
least-squares problem

    min_du  || S^-1 (G du - delta tau_d) ||^2 + eps || U^-1 du ||^2
    s.t.    lo <= du <= hi

(scipy's ``lsq_linear``, a bounded-variable least-squares method; Fossen 2021,
Sec. 11.2 for allocation as least squares), S the wrench scale of each axis, U the
acceptable deviation of each channel. The bounds are the channels' limits, and for
the CPs a box in which the linearisation holds: rotor speed at least half its trim
value (the force goes as rpm squared and vanishes at rest) and phase within
+-45 deg of its trim. What cannot be delivered, delta tau_d - G du, is returned.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import lsq_linear

from ..vehicle.model import VehicleModel

PHASE_BOX = np.pi / 4   # rad: largest phase change about the trim
SPEED_FLOOR = 0.5       # least CP speed as a fraction of its trim speed
REGULARISATION = 1e-6   # eps: picks the least-effort setting among those that deliver the wrench


@dataclass
class Allocation:
    """One allocated setting: channel deviations and the wrench they leave undelivered."""

    du: np.ndarray
    delivered: np.ndarray
    undelivered: np.ndarray


@dataclass
class Allocator:
    """Bounded least-squares allocation about a trim.

    Attributes
    ----------
    G : effectiveness (6 x nu) at the trim, N and N m per SI unit
    inputs : the channels the allocation may move
    lo, hi : bounds on their deviations from the trim (SI)
    wrench_scale : S, per axis (N, N m)
    input_scale : U, per channel (SI)
    """

    G: np.ndarray
    inputs: list[int]
    lo: np.ndarray
    hi: np.ndarray
    wrench_scale: np.ndarray
    input_scale: np.ndarray

    def allocate(self, wrench: np.ndarray) -> Allocation:
        """Channel deviations (all channels, SI) that deliver ``wrench`` (6, about the trim) best."""
        Gi = self.G[:, self.inputs]
        S_inv = 1.0 / self.wrench_scale
        A = np.vstack([S_inv[:, None] * Gi, np.sqrt(REGULARISATION) * np.diag(1.0 / self.input_scale)])
        b = np.concatenate([S_inv * np.asarray(wrench, float), np.zeros(len(self.inputs))])
        sol = lsq_linear(A, b, bounds=(self.lo, self.hi), method="bvls")
        du = np.zeros(self.G.shape[1])
        du[self.inputs] = sol.x
        delivered = self.G @ du
        return Allocation(du, delivered, np.asarray(wrench, float) - delivered)


def wrench_scale(G: np.ndarray, input_scale: np.ndarray) -> np.ndarray:
    """Per axis, the largest wrench one acceptable deviation of one channel makes (1 where none)."""
    s = np.max(np.abs(G) * np.asarray(input_scale)[None, :], axis=1)
    return np.where(s > 1e-9, s, 1.0)


def build_allocator(model: VehicleModel, G: np.ndarray, u_trim: np.ndarray, inputs: list[int],
                    input_scale: np.ndarray) -> Allocator:
    """The allocator of ``model`` about ``u_trim`` (bounds as in the module docstring)."""
    lo, hi = [], []
    for j in inputs:
        c = model.channels[j]
        a, b = c.lower - u_trim[j], c.upper - u_trim[j]
        if c.name.endswith("_phase"):
            a, b = -PHASE_BOX, PHASE_BOX
        elif c.name.startswith("cp") and c.name.endswith("_speed"):
            a = max(a, (SPEED_FLOOR - 1.0) * abs(u_trim[j])) if u_trim[j] >= 0 else a
            b = b if u_trim[j] >= 0 else min(b, (1.0 - SPEED_FLOOR) * abs(u_trim[j]))
        lo.append(a)
        hi.append(b)
    scale = np.asarray(input_scale, float)[inputs]
    return Allocator(G, list(inputs), np.array(lo), np.array(hi), wrench_scale(G[:, inputs], scale), scale)
