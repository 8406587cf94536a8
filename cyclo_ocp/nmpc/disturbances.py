"""Ocean current (constant plus first-order Gauss-Markov) and measurement noise, seeded.

The slowly varying part of the current is a first-order Gauss-Markov process per NED axis,
dv/dt = -v / T + w (Fossen 2021 Sec. 10.3.1), sampled exactly at the controller's sample
time: v_{k+1} = e^{-h/T} v_k + sigma sqrt(1 - e^{-2h/T}) n_k with n_k ~ N(0, 1), so that its
stationary standard deviation is sigma. Measurement noise is white and Gaussian per state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CurrentSettings:
    """Mean current (NED, m/s) plus a Gauss-Markov part of standard deviation ``sigma_m_s``."""

    mean_m_s: tuple = (0.0, 0.0, 0.0)
    sigma_m_s: float = 0.0
    time_constant_s: float = 60.0


class GaussMarkovCurrent:
    """The current seen by the plant, advanced one sample at a time."""

    def __init__(self, s: CurrentSettings, rng: np.random.Generator):
        self.s, self.rng = s, rng
        self.mean = np.asarray(s.mean_m_s, float)
        self.dev = np.zeros(3)
        if s.sigma_m_s > 0:
            self.dev[:2] = rng.normal(0.0, s.sigma_m_s, 2)  # start in the stationary distribution
        self.dev[2] = 0.0

    def value(self) -> np.ndarray:
        return self.mean + self.dev

    def advance(self, h: float) -> None:
        if self.s.sigma_m_s <= 0:
            return
        a = math.exp(-h / self.s.time_constant_s)
        n = self.rng.normal(0.0, 1.0, 3)
        n[2] = 0.0  # horizontal current only
        self.dev = a * self.dev + self.s.sigma_m_s * math.sqrt(1 - a * a) * n


@dataclass(frozen=True)
class NoiseSettings:
    """Standard deviations of the measurement noise on what the controller sees."""

    position_m: float = 0.0
    attitude_rad: float = 0.0
    velocity_m_s: float = 0.0
    rate_rad_s: float = 0.0

    def sigmas(self) -> np.ndarray:
        return np.repeat([self.position_m, self.attitude_rad, self.velocity_m_s, self.rate_rad_s], 3)


def measure(x: np.ndarray, s: NoiseSettings, rng: np.random.Generator) -> np.ndarray:
    """x plus white Gaussian noise (one draw per state, always drawn: the stream stays aligned)."""
    return np.asarray(x, float) + s.sigmas() * rng.normal(0.0, 1.0, x.size)
