"""The plant's CP force map: a dense interpolant of the reference blade-element model's map.

The shipped map (:func:`cyclo_ocp.propeller.map.load_map`) holds a structured grid in the
invariant coordinates of the rotor's rotational symmetry: signed rpm x phase-frame inflow
W = V e^{-i gamma} on a Cartesian grid clipped to |W| <= v_max (2.5 m/s), each point evaluated at
a random phase. Mapping every grid point back to (omega, wp, wq) with G = F e^{-i gamma}
gives G and the power on a regular grid; the corners outside the disc (and any point the
reference did not converge at) are filled from the nearest valid neighbour. A trilinear
CasADi interpolant of (Re G, Im G, P) then gives F = e^{i gamma} G at any operating point,
so the plant's CP forces come from the reference model, not from the controller's
polynomial surrogate.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np


@lru_cache(maxsize=2)
def _grid_tables(path: str | None = None):
    from scipy.spatial import cKDTree

    from ..propeller.map import load_map

    data = load_map(path)["sets"]["train"]
    grid = data["kind"] == 0
    om, ph = data["omega"][grid], data["phase"][grid]
    V = data["vx"][grid] + 1j * data["vz"][grid]
    F = data["fx"][grid] + 1j * data["fz"][grid]
    W = V * np.exp(-1j * ph)
    Gc = F * np.exp(-1j * ph)
    P = data["power"][grid]
    ok = data["converged"][grid] & np.isfinite(Gc) & np.isfinite(P)
    oms = np.unique(np.round(om, 9))
    wps = np.unique(np.round(W.real, 9))
    wqs = np.unique(np.round(W.imag, 9))
    shape = (oms.size, wps.size, wqs.size)
    table = np.full(shape + (3,), np.nan)
    io = np.searchsorted(oms, np.round(om, 9))
    ip = np.searchsorted(wps, np.round(W.real, 9))
    iq = np.searchsorted(wqs, np.round(W.imag, 9))
    vals = np.stack([Gc.real, Gc.imag, P], axis=1)
    table[io[ok], ip[ok], iq[ok]] = vals[ok]
    have = np.isfinite(table[..., 0])
    # fill the holes from the nearest valid grid point (in grid-index units)
    pts = np.argwhere(have)
    tree = cKDTree(pts)
    holes = np.argwhere(~have)
    if holes.size:
        _, nn = tree.query(holes)
        src = pts[nn]
        table[holes[:, 0], holes[:, 1], holes[:, 2]] = table[src[:, 0], src[:, 1], src[:, 2]]
    return oms, wps, wqs, table, int(have.sum()), int(np.prod(shape))


@lru_cache(maxsize=2)
def reference_interpolant(method: str = "linear") -> ca.Function:
    """``(omega, wp, wq) -> [Re G, Im G, P]`` on the reference map's invariant grid."""
    oms, wps, wqs, table, _, _ = _grid_tables()
    # CasADi wants the values flattened with the first grid axis fastest
    flat = np.transpose(table, (2, 1, 0, 3)).reshape(-1, 3)
    return ca.interpolant("cp_reference_map", method, [oms, wps, wqs], flat.ravel())


def grid_coverage() -> dict:
    oms, wps, wqs, _, valid, total = _grid_tables()
    return {"rpm_points": int(oms.size), "inflow_points": [int(wps.size), int(wqs.size)],
            "valid_fraction": valid / total, "rpm_max": float(oms.max() * 30 / np.pi),
            "inflow_max_m_s": float(wps.max())}


def reference_force_map(method: str = "linear"):
    """A force map ``(omega, phase, vx, vz) -> (fx, fz, power)`` for :func:`build_model`."""
    interp = reference_interpolant(method)
    om_max = float(_grid_tables()[0].max())
    w_max = float(_grid_tables()[1].max())

    def fmap(omega, phase, vx, vz):
        c, s = ca.cos(phase), ca.sin(phase)
        wp, wq = c * vx + s * vz, c * vz - s * vx
        # the interpolant clamps nothing: keep the query inside the table
        q = ca.vertcat(ca.fmin(ca.fmax(omega, -om_max), om_max), ca.fmin(ca.fmax(wp, -w_max), w_max),
                       ca.fmin(ca.fmax(wq, -w_max), w_max))
        g = interp(q)
        return c * g[0] - s * g[1], s * g[0] + c * g[1], g[2]

    return fmap
