"""Performance helpers of the reference model: propeller coefficients, rpm, phase for a direction."""

from __future__ import annotations

import numpy as np

from .reference import evaluate_many
from .rotor import Rotor


def thrust_coefficients(rotor: Rotor, omega, v_forward, phase) -> dict:
    """Propeller coefficients of seed Eqs. 13-15 (with the d^2 fix of Eq. 14).

    The vehicle moves along +x at ``v_forward``, so the free stream is
    ``(-v_forward, 0)``; thrust is the force component along the motion (+x).

    ``K_T = T / (0.5 rho d b u^2)``, ``K_Q = Q / (0.25 rho d^2 b u^2)`` with
    ``Q = P/|omega|`` the torque in the sense of rotation, and
    ``eta = lambda K_T / K_Q = T V / (Q |omega|) = T V / P``, ``lambda = V/u``,
    ``u = |omega| R``.  (Seed Eq. 14 as printed, ``0.25 rho d b u^2``, is short
    of a length; with ``d^2`` Eq. 15 holds.)

    Parameters
    ----------
    rotor : Rotor
    omega : array_like
        Signed rotor speed [rad/s] (nonzero).
    v_forward : array_like
        Vehicle speed along +x [m/s].
    phase : array_like
        Phase [rad].

    Returns
    -------
    dict
        ``K_T``, ``K_Q``, ``eta``, ``lambda``, ``thrust`` [N], ``lift`` [N] (-Fz),
        ``torque`` [N m], ``power`` [W], ``converged``.  Coefficients are NaN
        where ``omega == 0``.
    """
    omega, v_forward, phase = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (omega, v_forward, phase)))
    res = evaluate_many(rotor, omega, phase, -v_forward, np.zeros_like(v_forward))
    u = np.abs(omega) * rotor.radius
    d, b, rho = rotor.diameter, rotor.span, rotor.rho
    with np.errstate(divide="ignore", invalid="ignore"):
        u2 = np.where(u > 0, u * u, np.nan)
        q_shaft = res["power"] / np.where(omega != 0, np.abs(omega), np.nan)
        k_t = res["fx"] / (0.5 * rho * d * b * u2)
        k_q = q_shaft / (0.25 * rho * d * d * b * u2)
        eta = res["fx"] * v_forward / res["power"]
        lam = v_forward / np.where(u > 0, u, np.nan)
    return {"K_T": k_t, "K_Q": k_q, "eta": eta, "lambda": lam, "thrust": res["fx"],
            "lift": -res["fz"], "torque": res["torque"], "power": res["power"],
            "converged": res["converged"]}


def rpm_to_omega(rpm):
    """Convert rpm (signed) to rad/s."""
    return np.asarray(rpm, dtype=float) * (2.0 * np.pi / 60.0)


def tilt_in_rotation_sense_deg(force, omega) -> float:
    """Angle [deg] of a hover resultant ``force = (fx, fz)`` (rotor axes, phase 0) from the
    vertical (-z), positive in the rotor's sense of rotation (-x for ``omega`` > 0), the
    sense in which Benedict's measured tilts are compared (docs/propeller_reference.md)."""
    fx, fz = force
    return -float(np.sign(omega) * np.degrees(np.arctan2(fx, -fz)))


def phase_for_direction(rotor: Rotor, omega, v_inf, direction, iterations: int = 12, tol: float = 1.0e-5):
    """Phase that points the averaged force along ``direction``.

    Secant iteration on the angle error ``e(gamma) = direction - angle(F)``,
    started from the ideal-force guess ``gamma = direction + pi/2`` with unit
    slope (exact in still fluid by the rotational symmetry).  Steps are limited to
    30 deg because in forward flight the force can turn ~3 deg per degree of
    phase near pure thrust (a plain fixed point diverges there).

    Parameters
    ----------
    rotor : Rotor
    omega : array_like
        Signed rotor speed [rad/s].
    v_inf : tuple of array_like
        (Vx, Vz) free stream relative to the hub [m/s].
    direction : array_like
        Wanted force direction, angle from +x toward +z [rad]
        (0 forward, pi/2 down, pi aft, -pi/2 up).
    iterations : int, optional
    tol : float, optional
        Angle tolerance [rad].

    Returns
    -------
    phase : ndarray
        Phase [rad] in [0, 2 pi).
    result : dict
        :func:`evaluate_many` output at that phase (plus ``angle_error`` [rad]).
    """
    omega, vx, vz, direction = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                     for x in (omega, v_inf[0], v_inf[1], direction)))

    def error(ph):
        r = evaluate_many(rotor, omega, ph, vx, vz)
        return np.angle(np.exp(1j * (direction - np.arctan2(r["fz"], r["fx"])))), r

    phase = direction + 0.5 * np.pi                    # d(gamma) has angle gamma - pi/2
    err, res = error(phase)
    slope = np.full(phase.shape, -1.0)                 # d err / d gamma in still fluid
    for _ in range(iterations):
        if np.all(np.abs(err) < tol):
            break
        step = np.clip(-err / np.where(np.abs(slope) > 0.05, slope, -0.05), -np.pi / 6, np.pi / 6)
        step = np.where(np.abs(err) < tol, 0.0, step)
        new_err, new_res = error(phase + step)
        moved = step != 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            slope = np.where(moved, (new_err - err) / np.where(moved, step, 1.0), slope)
        slope = np.where(slope < 0.0, slope, -1.0)     # keep the descent direction sane
        phase, err, res = phase + step, new_err, new_res
    res = dict(res, angle_error=err)
    return np.mod(phase, 2.0 * np.pi), res
