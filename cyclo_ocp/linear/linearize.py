"""Exact linearisation about a trim: A, B, C, D from CasADi Jacobians as a named StateSpace.

    delta x_dot = A delta x + B delta u,     y = C delta x + D delta u

with A = df/dx, B = df/du at the trim (automatic differentiation of the model's SX
expression, not finite differences), C the rows of the measured states and D = 0.
Signals carry the SI names of :mod:`cyclo_ocp.names` (``z_m``, ``theta_rad``) and of
the control channels (``cp1_speed_rad_s``).
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from ..names import NX, STATE_INDEX, STATES
from ..vehicle.model import VehicleModel

STATE_SIGNALS = [s.column for s in STATES]


def input_signals(model: VehicleModel) -> list[str]:
    """Input names of the linear model: ``<channel>_<SI unit>``."""
    return [f"{c.name}_{c.unit}" for c in model.channels]


@lru_cache(maxsize=16)
def jacobian_functions(model: VehicleModel) -> ca.Function:
    """CasADi function (x, u, current) -> (A, B, dtau/du), built once per model."""
    x = ca.SX.sym("x", NX)
    u = ca.SX.sym("u", model.nu)
    cur = ca.SX.sym("c", 3)
    xdot = model.f(x, u, cur)
    tau, _ = model.loads(x, u, cur)
    return ca.Function("linearisation", [x, u, cur], [ca.jacobian(xdot, x), ca.jacobian(xdot, u), ca.jacobian(tau, u)])


def jacobians(model: VehicleModel, x, u, current=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Exact A (12x12) and B (12 x nu) of ``model.f`` at (x, u)."""
    A, B, _ = jacobian_functions(model)(np.asarray(x, float), np.asarray(u, float), np.asarray(current, float))
    return np.array(A), np.array(B)


def effectiveness(model: VehicleModel, x, u, current=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The actuators' effectiveness G = d tau / d u (6 x nu; N, N m per SI unit of control)."""
    return np.array(jacobian_functions(model)(np.asarray(x, float), np.asarray(u, float),
                                              np.asarray(current, float))[2])


def output_matrix(output_keys: list[str]) -> np.ndarray:
    """C that picks the measured states (problem-file keys) out of the 12 (SI)."""
    C = np.zeros((len(output_keys), NX))
    for i, k in enumerate(output_keys):
        C[i, STATE_INDEX[k]] = 1.0
    return C


def linearize(model: VehicleModel, x, u, output_keys: list[str], current=(0.0, 0.0, 0.0),
              name: str = "") -> "control.StateSpace":
    """The linearised vehicle at (x, u) as a continuous ``control.StateSpace``.

    Parameters
    ----------
    model : the vehicle
    x, u : operating point (SI), usually a trim
    output_keys : state keys of the sensors (rows of C)
    current : NED ocean current (m/s)

    Returns
    -------
    control.StateSpace with states named as :data:`STATE_SIGNALS`, inputs as
    :func:`input_signals`, outputs as the measured states' SI columns.
    """
    import control  # imported when needed: it costs seconds (scipy.signal), and a bad input needs none of it

    A, B = jacobians(model, x, u, current)
    C = output_matrix(output_keys)
    D = np.zeros((len(output_keys), model.nu))
    return control.ss(A, B, C, D, states=STATE_SIGNALS, inputs=input_signals(model),
                      outputs=[STATES[STATE_INDEX[k]].column for k in output_keys], name=name or model.name)


def finite_difference_jacobians(model: VehicleModel, x, u, current=(0.0, 0.0, 0.0),
                                rel_step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference A and B of ``model.f`` (the check on the exact ones).

    Each step is ``rel_step * max(1, |value|)``; the truncation error is O(step^2).
    """
    x = np.asarray(x, float)
    u = np.asarray(u, float)

    def col(vec, k, which):
        h = rel_step * max(1.0, abs(vec[k]))
        plus, minus = vec.copy(), vec.copy()
        plus[k] += h
        minus[k] -= h
        fp = model.xdot(plus, u, current) if which == "x" else model.xdot(x, plus, current)
        fm = model.xdot(minus, u, current) if which == "x" else model.xdot(x, minus, current)
        return (fp - fm) / (2 * h)

    A = np.column_stack([col(x, k, "x") for k in range(NX)])
    B = np.column_stack([col(u, k, "u") for k in range(model.nu)])
    return A, B


def finite_difference_error(model: VehicleModel, x, u, current=(0.0, 0.0, 0.0)) -> dict:
    """Largest difference between the exact and central-difference Jacobians, relative to
    the largest entry of each matrix."""
    A, B = jacobians(model, x, u, current)
    Af, Bf = finite_difference_jacobians(model, x, u, current)
    return {"A": float(np.max(np.abs(A - Af)) / max(np.max(np.abs(A)), 1e-300)),
            "B": float(np.max(np.abs(B - Bf)) / max(np.max(np.abs(B)), 1e-300))}
