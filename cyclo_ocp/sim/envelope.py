"""How far a run took the CP surrogate outside the envelope it was fitted over.

The surrogate (``data/propeller/cp_surrogate_energy.json``; the former direct fit ``cp_surrogate.json``) is a polynomial fit of the
reference model over |rotor speed| <= rpm_max and hub inflow |V| <= v_max; outside
that box it extrapolates and its forces and power are not to be trusted. The hub
inflow is the free stream a rotor sees, ``-(U_r + Omega x r_hub)`` in the rotor
plane (body x-z), with ``U_r`` the velocity relative to the water (seed Eq. 7 with a
current, Fossen 2021 Sec. 10.3), exactly as :func:`cyclo_ocp.physics.cycloidal.hub_free_stream`.
"""

from __future__ import annotations

import numpy as np

from ..physics.frames import rotation_body_to_ned
from ..units import RPM


def surrogate_envelope() -> dict:
    """The fitted box: ``rpm_max`` and ``inflow_max_m_s`` of the shipped surrogate."""
    from ..propeller.surrogate import load_surrogate

    grid = load_surrogate().data["grid"]["train_grid"]
    return {"rpm_max": float(max(abs(v) for v in grid["rpm"][:2])),
            "inflow_max_m_s": float(max(abs(v) for v in grid["w_cartesian"][:2]))}


def hub_inflow(x: np.ndarray, position, current=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Speed (m/s) of the free stream in the rotor plane at a hub, for states x (n, 12).

    ``current`` is one NED current (3,) or one per sample (n, 3).
    """
    x = np.atleast_2d(np.asarray(x, float))
    vc = np.asarray(current, float)
    if np.any(vc):
        R = np.stack([np.asarray(rotation_body_to_ned(*xk[3:6]), float) for xk in x])
        nu_r = x[:, 6:9] - np.einsum("kji,j->ki" if vc.ndim == 1 else "kji,kj->ki", R, vc)  # R^T v_c
    else:
        nu_r = x[:, 6:9]
    v_hub = nu_r + np.cross(x[:, 9:12], np.asarray(position, float))
    return np.hypot(v_hub[:, 0], v_hub[:, 2])


def envelope_report(model, tr, current=(0.0, 0.0, 0.0), envelope: dict | None = None) -> dict | None:
    """``surrogate_envelope_exceeded`` and the worst point of a trajectory (None without CPs).

    Returns
    -------
    dict or None
        ``exceeded`` (bool), ``envelope`` (the fitted box), ``max_rpm``, ``max_inflow_m_s``,
        and ``worst``: the sample furthest outside (``t_s``, ``cp``, ``rpm``, ``inflow_m_s``,
        ``excess``: the largest of rpm/rpm_max and inflow/inflow_max, > 1 outside).
    """
    if not model.cps or tr is None or len(tr.t) == 0:
        return None
    env = envelope or surrogate_envelope()
    worst, max_rpm, max_v = None, 0.0, 0.0
    for cp in model.cps:
        j = model.channel_index(f"{cp.name}_speed")
        rpm = np.abs(tr.u[:, j]) / RPM
        v = hub_inflow(tr.x, cp.position, current)
        excess = np.maximum(rpm / env["rpm_max"], v / env["inflow_max_m_s"])
        k = int(np.argmax(excess))
        max_rpm, max_v = max(max_rpm, float(rpm.max())), max(max_v, float(v.max()))
        if worst is None or excess[k] > worst["excess"]:
            worst = {"t_s": float(tr.t[k]), "cp": cp.name, "rpm": float(rpm[k]), "inflow_m_s": float(v[k]),
                     "excess": float(excess[k])}
    return {"exceeded": bool(worst["excess"] > 1.0 + 1e-9), "envelope": env, "max_rpm": max_rpm,
            "max_inflow_m_s": max_v, "worst": worst}
