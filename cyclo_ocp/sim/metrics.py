"""Manoeuvre figures, as the seed paper reports them, computed from a trajectory."""

from __future__ import annotations

import math

import numpy as np

from ..units import J_PER_WH
from .integrate import Trajectory

# Steady turning: the two halves of the steady window agree to within these
STEADY_REL = 0.02          # relative change of yaw rate and speed
STEADY_ABS_RATE = 0.02     # deg/s
STEADY_ABS_SPEED = 0.005   # m/s
STEADY_MIN_TURN_DEG = 90.0  # a circle fitted to less than this arc is not a radius


def fit_circle(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares circle through plan-view points (Kasa 1976): (xc, yc, radius) in m."""
    A = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    b = x**2 + y**2
    (xc, yc, c), *_ = np.linalg.lstsq(A, b, rcond=None)
    return float(xc), float(yc), float(math.sqrt(max(c + xc**2 + yc**2, 0.0)))


def energy_summary(tr: Trajectory, until: float | None = None) -> dict:
    """Shaft energy per propulsor and in total (Wh), up to ``until`` (s) if given."""
    t, P = tr.t, tr.power
    if until is not None:
        keep = t <= until + 1e-9
        t, P = t[keep], P[keep]
    if P.size == 0 or len(t) < 2:
        return {"energy_Wh": 0.0, "energy_Wh_each": {}}
    e = np.trapezoid(P, t, axis=0) / J_PER_WH
    return {"energy_Wh": float(e.sum()), "energy_Wh_each": dict(zip(tr.power_names, map(float, e)))}


def mean_power_each(tr: Trajectory, until: float) -> dict:
    """Time-averaged shaft power per propulsor over [0, until] (W)."""
    e = energy_summary(tr, until)["energy_Wh_each"]
    return {k: v * J_PER_WH / max(until, 1e-9) for k, v in e.items()}


def turning_circle(tr: Trajectory, steady_window_s: float) -> dict:
    """Steady turning figures over the last ``steady_window_s`` seconds.

    Radius from a circle fitted to the plan-view track; drift angle beta = atan(v/u)
    (positive when the bow points inside a starboard turn... sign as in Fossen: v/u);
    yaw rate, pitch and roll as means; speed = horizontal speed over ground.
    """
    keep = tr.t >= tr.t[-1] - steady_window_s
    X = tr.x[keep]
    steady, why = steady_turn(tr.t[keep], X)
    _, _, R = fit_circle(X[:, 0], X[:, 1])
    u, v = X[:, 6], X[:, 7]
    out = {
        "steady": steady,
        "message": why,
        "radius_m": R if steady else None,
        "drift_deg": float(np.degrees(np.mean(np.arctan2(v, u)))),
        "yaw_rate_deg_s": float(np.degrees(np.mean(X[:, 11]))),
        "pitch_deg": float(np.degrees(np.mean(X[:, 4]))),
        "roll_deg": float(np.degrees(np.mean(X[:, 3]))),
        "speed_m_s": float(np.mean(np.hypot(u, v))),
        "depth_change_m": float(tr.x[-1, 2] - tr.x[0, 2]),
        "power_W": float(np.mean(tr.power[keep].sum(axis=1))) if tr.power.size else 0.0,
    }
    out["power_W_each"] = dict(zip(tr.power_names, map(float, tr.power[keep].mean(axis=0)))) if tr.power.size else {}
    return out


def steady_turn(t: np.ndarray, X: np.ndarray) -> tuple[bool, str]:
    """Whether a window of a turn is steady: yaw rate and speed the same in both halves,
    and enough of a circle swept for a fitted radius to mean something."""
    if len(t) < 4 or t[-1] - t[0] <= 0:
        return False, "steady window holds too few samples"
    half = t < 0.5 * (t[0] + t[-1])
    r = np.degrees(X[:, 11])
    U = np.hypot(X[:, 6], X[:, 7])
    r1, r2, U1, U2 = r[half].mean(), r[~half].mean(), U[half].mean(), U[~half].mean()
    turned = float(np.degrees(abs(np.unwrap(X[:, 5])[-1] - X[0, 5])))
    if abs(r2 - r1) > STEADY_REL * abs(r2) + STEADY_ABS_RATE:
        return False, f"yaw rate still changing over the steady window ({r1:.3g} -> {r2:.3g} deg/s)"
    if abs(U2 - U1) > STEADY_REL * abs(U2) + STEADY_ABS_SPEED:
        return False, f"speed still changing over the steady window ({U1:.3g} -> {U2:.3g} m/s)"
    if turned < STEADY_MIN_TURN_DEG:
        return False, f"only {turned:.0f} deg of heading swept in the steady window (need {STEADY_MIN_TURN_DEG:.0f})"
    return True, ""


def hull_outline(x: np.ndarray, length: float, beam: float) -> np.ndarray:
    """Plan-view corners of the hull (a length x beam rectangle about the CB) per sample."""
    psi = x[:, 5]
    c, s = np.cos(psi), np.sin(psi)
    pts = []
    for dx, dy in ((length / 2, beam / 2), (length / 2, -beam / 2), (-length / 2, beam / 2), (-length / 2, -beam / 2)):
        pts.append(np.column_stack([x[:, 0] + c * dx - s * dy, x[:, 1] + s * dx + c * dy]))
    return np.vstack(pts)


def time_to_heading_change(tr: Trajectory, change_deg: float) -> float | None:
    psi = np.unwrap(tr.x[:, 5])
    d = np.abs(np.degrees(psi - psi[0]))
    hit = np.nonzero(d >= change_deg - 1e-3)[0]  # a terminal equality met to solver tolerance counts
    if hit.size == 0:
        return None
    k = int(hit[0])
    if k == 0:
        return 0.0
    # linear interpolation between the bracketing samples
    f = (change_deg - d[k - 1]) / (d[k] - d[k - 1])
    return float(tr.t[k - 1] + f * (tr.t[k] - tr.t[k - 1]))


def uturn(tr: Trajectory, heading_change_deg: float, length: float, beam: float) -> dict:
    """U-turn figures: time to the heading change, area swept, advance and transfer.

    The area swept is that of the convex hull of the hull's plan-view outline over the
    manoeuvre (up to the heading change, or the whole run if it is never reached).
    """
    t_u = time_to_heading_change(tr, heading_change_deg)
    end = tr.t <= (t_u if t_u is not None else tr.t[-1]) + 1e-9
    X = tr.x[end]
    pts = hull_outline(X, length, beam)
    from scipy.spatial import ConvexHull  # scipy.spatial is slow to import; only U-turns need it

    area = float(ConvexHull(pts).volume) if len(pts) >= 3 else 0.0
    psi0 = tr.x[0, 5]
    dx, dy = X[:, 0] - X[0, 0], X[:, 1] - X[0, 1]
    along = dx * math.cos(psi0) + dy * math.sin(psi0)
    across = -dx * math.sin(psi0) + dy * math.cos(psi0)
    r = X[:, 11]
    out = {"time_s": t_u, "reached": t_u is not None, "area_m2": area,
           "advance_m": float(along.max()), "transfer_m": float(across[-1]),
           "mean_yaw_rate_deg_s": float(np.degrees(abs(np.unwrap(X[:, 5])[-1] - X[0, 5])) / max(tr.t[end][-1], 1e-9)),
           "peak_yaw_rate_deg_s": float(np.degrees(np.max(np.abs(r)))),
           "max_drift_deg": float(np.degrees(np.max(np.abs(np.arctan2(X[:, 7], np.maximum(np.abs(X[:, 6]), 1e-6)))))),
           "final_speed_m_s": float(np.hypot(X[-1, 6], X[-1, 7]))}
    out.update(energy_summary(tr, t_u))
    out["power_W_each"] = mean_power_each(tr, tr.t[end][-1])
    return out


def heave(tr: Trajectory, depth_change_m: float) -> dict:
    """Heave figures: time to change depth by ``depth_change_m``, surge advance meanwhile, pitch."""
    dz = tr.x[:, 2] - tr.x[0, 2]
    hit = np.nonzero(np.abs(dz) >= depth_change_m)[0]
    t_h = None
    if hit.size:
        k = int(hit[0])
        f = (depth_change_m - abs(dz[k - 1])) / (abs(dz[k]) - abs(dz[k - 1])) if k else 0.0
        t_h = float(tr.t[k - 1] + f * (tr.t[k] - tr.t[k - 1])) if k else 0.0
    end = tr.t <= (t_h if t_h is not None else tr.t[-1]) + 1e-9
    X = tr.x[end]
    adv = np.hypot(X[:, 0] - X[0, 0], X[:, 1] - X[0, 1])
    theta = np.degrees(X[:, 4])
    out = {"time_s": t_h, "reached": t_h is not None, "depth_change_m": float(dz[end][-1]),
           "advance_m": float(adv[-1]), "max_advance_m": float(adv.max()),
           "pitch_deg": float(theta[np.argmax(np.abs(theta))]), "final_pitch_deg": float(theta[-1]),
           "max_abs_pitch_deg": float(np.max(np.abs(theta))),
           "mean_descent_rate_m_s": float(dz[end][-1] / max(tr.t[end][-1], 1e-9)),
           "power_W": float(np.mean(tr.power[end].sum(axis=1))) if tr.power.size else 0.0}
    out.update(energy_summary(tr, t_h))
    out["power_W_each"] = mean_power_each(tr, tr.t[end][-1])
    return out


def straight(tr: Trajectory, window_s: float) -> dict:
    keep = tr.t >= tr.t[-1] - window_s
    X = tr.x[keep]
    return {"speed_m_s": float(np.mean(np.hypot(X[:, 6], X[:, 7]))),
            "pitch_deg": float(np.degrees(np.mean(X[:, 4]))),
            "roll_deg": float(np.degrees(np.mean(X[:, 3]))),
            "depth_change_m": float(tr.x[-1, 2] - tr.x[0, 2]),
            "power_W": float(np.mean(tr.power[keep].sum(axis=1))) if tr.power.size else 0.0}


def manoeuvre_figures(tr: Trajectory, manoeuvre, length: float, beam: float) -> dict:
    """Dispatch on ``manoeuvre.kind`` and always add the whole-run energy."""
    kind = manoeuvre.kind
    if kind == "turning_circle":
        out = turning_circle(tr, manoeuvre.steady_window_s)
    elif kind == "uturn":
        out = uturn(tr, manoeuvre.heading_change_deg, length, beam)
    elif kind == "heave":
        out = heave(tr, manoeuvre.depth_change_m)
    elif kind == "straight":
        out = straight(tr, manoeuvre.steady_window_s)
    else:
        out = {}
    out["kind"] = kind
    out["run_energy_Wh"] = energy_summary(tr)["energy_Wh"]
    return out
