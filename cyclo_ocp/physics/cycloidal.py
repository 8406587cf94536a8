"""Cycloidal propeller (CP) actuator: hub kinematics and the body load of one rotor.

The force map itself (a smooth surrogate of the blade-element model) lives in
``cyclo_ocp.propeller``; here it is any callable
``force_map(omega, phase, vx, vz) -> (fx, fz, power)`` in rotor axes: the rotor plane
is the body x-z plane, the rotor axis body +y, ``omega`` the signed rotor speed
(rad/s, positive right-handed about +y), (vx, vz) the free stream relative to the
hub and (fx, fz) the mean force the water exerts on the rotor.
"""

from __future__ import annotations

import casadi as ca


def hub_free_stream(nu, position):
    """Free stream at a CP hub in rotor axes: -(U + Omega x r) projected on the x-z plane."""
    r = ca.DM(list(position))
    v_hub = nu[0:3] + ca.cross(nu[3:6], r)
    return -v_hub[0], -v_hub[2]


def scaled(map_out, cp):
    """The force map's ``(fx, fz, power)`` times the rotor's scale factors.

    A factor of exactly 1 adds no operation, so the default model's CasADi graph (and the
    hash of its compiled code) is the one of the unscaled map.
    """
    fx, fz, power = map_out
    kt = getattr(cp, "thrust_scale", 1.0)
    kp = getattr(cp, "power_scale", 1.0)
    if kt != 1.0:
        fx, fz = kt * fx, kt * fz
    if kp != 1.0:
        power = kp * power
    return fx, fz, power


def cp_load(nu, speed, phase, cp, force_map, torque_eps=0.5):
    """Generalised force about the CB and shaft power of one CP.

    Parameters
    ----------
    nu : 6-vector, body velocity relative to the water
    speed : scalar, rotor speed in the rotor's own spin sense (rad/s)
    phase : scalar, CP phase (rad), 0 = force up, pi/2 = forward (project convention)
    cp : object with ``position`` (m, body) and ``spin`` (+1 or -1 about body +y); optional
        ``thrust_scale`` and ``power_scale`` (dimensionless, default 1) multiply the map's
        force and power
    force_map : callable, see module docstring
    torque_eps : float (rad/s), regularises the reaction torque Q = P omega / (omega^2 + eps^2)
        so that it stays finite at zero rotor speed

    Returns
    -------
    (tau, power) : 6-vector (N, N m), shaft power (W)
    """
    omega = cp.spin * speed
    vx, vz = hub_free_stream(nu, cp.position)
    fx, fz, power = scaled(force_map(omega, phase, vx, vz), cp)
    force = ca.vertcat(fx, 0, fz)
    r = ca.DM(list(cp.position))
    # The motor turns the rotor with torque Q about +y (sign of omega); the hull reacts.
    torque = power * omega / (omega * omega + torque_eps**2)
    moment = ca.cross(r, force) + ca.vertcat(0, -torque, 0)
    return ca.vertcat(force, moment), power
