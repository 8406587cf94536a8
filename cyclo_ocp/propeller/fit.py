"""Least-squares fit of the smooth CP surrogate (:mod:`cyclo_ocp.propeller.surrogate`).

The map (:mod:`cyclo_ocp.propeller.map`) holds reference-model samples
(omega, phase, vx, vz) -> (fx, fz, power).  Each sample is rotated into the
phase frame (W = V e^{-i gamma}, G = F e^{-i gamma}); Re G, Im G and P0 are then
linear in the surrogate coefficients and are fitted separately by ridge-
regularised linear least squares on column-normalised design matrices.  The
monomial degree is chosen per quantity (force: Re G and Im G together; power)
by the error on a validation set drawn at random over the 4-D envelope; the
final report is on a separate held-out set (also random over the envelope).
Errors are vector-force magnitudes |F_s - F_ref| in % of the peak force
magnitude over the map, and |P_s - P_ref| in % of the peak |power|.
"""

from __future__ import annotations

import datetime as _dt
from typing import Sequence

import numpy as np

from .surrogate import (COMPONENTS, SCHEMA, CPSurrogate, _BASE_POWER, basis_columns,
                        invariant_terms, rotate_in)

__all__ = [
    "BOUNDS",
    "DEFAULT_LOSS",
    "ENERGY_FORCE_WEIGHT",
    "loss_terms",
    "fit_loss",
    "stopped_rotor_drag_min",
    "energy_violation",
    "to_invariants",
    "design_matrix",
    "solve_ridge",
    "fit_arrays",
    "error_report",
    "fit_map",
    "synthetic_reference",
]

#: accuracy targets, % of peak (force magnitude / |power|)
BOUNDS = {"force_rms_pct": 2.0, "force_worst_pct": 5.0,
          "power_rms_pct": 2.0, "power_worst_pct": 5.0}

DEFAULT_K_RANGE = tuple(range(2, 19, 2))   # K and K-1 both used: even K covers all degrees
DEFAULT_EPS = 0.05      # m/s, regularisation of sigma = |(u, wp, wq)|
DEFAULT_RIDGE = 1e-9    # relative (columns normalised to unit RMS)
#: energy form (surrogate.py): K of h (exponent, a+b odd) and q (root loss, a+b even), radial
#: powers of q, and the floor of the relative power weighting (fraction of the peak power).
#: 60 + 50 terms: the loss's derivatives cost about as much as a fifth of the force's
#: (docs/propeller_reference.md, the trade-off table); h buys more accuracy per term than q
DEFAULT_LOSS = {"K_h": 10, "K_q": 6, "radial_q": (0, 1), "floor": 0.005, "peak_weight": 3.0}
#: energy form: the force fit's weighting, 1 / max(|F|, 1 % of peak) + 50 / peak. The force's
#: error enters the power as (F_s - F_ref) . U, so the low-load corners where the trims sit
#: (1-4 N at 1.5 m/s) need the force relative to its level, the peak an absolute fit
ENERGY_FORCE_WEIGHT = {"weight_floor": 0.01, "weight_peak": 50.0}


def to_invariants(R, omega, phase, vx, vz, fx=None, fz=None):
    """Blade speed u, phase-frame inflow (wp, wq) and, if forces are given, (Re G, Im G)."""
    omega, phase, vx, vz = (np.asarray(a, dtype=float) for a in (omega, phase, vx, vz))
    wp, wq, c, s = rotate_in(phase, vx, vz)
    u = omega * R
    if fx is None:
        return u, wp, wq
    fx, fz = np.asarray(fx, dtype=float), np.asarray(fz, dtype=float)
    # G = F e^{-i gamma}
    gr = c * fx + s * fz
    gi = c * fz - s * fx
    return u, wp, wq, gr, gi


def design_matrix(terms, base_power, u, wp, wq, eps, vscale) -> np.ndarray:
    cols = basis_columns(terms, base_power, np.asarray(u, float), np.asarray(wp, float),
                         np.asarray(wq, float), eps, vscale)
    if not cols:
        return np.zeros((np.size(u), 0))
    return np.column_stack([np.broadcast_to(c, np.shape(u)) for c in cols])


def solve_ridge(A: np.ndarray, y: np.ndarray, ridge: float = DEFAULT_RIDGE,
                w: np.ndarray | None = None) -> np.ndarray:
    """argmin ||w (A c - y)||^2 + ridge * n * ||D c||^2 with D the column RMS scaling."""
    if w is not None:
        A = A * w[:, None]
        y = y * w
    n = A.shape[0]
    scale = np.sqrt(np.mean(A * A, axis=0))
    scale[scale == 0] = 1.0
    As = A / scale
    if ridge > 0:
        As = np.vstack([As, np.sqrt(ridge * n) * np.eye(A.shape[1])])
        y = np.concatenate([y, np.zeros(A.shape[1])])
    cs, *_ = np.linalg.lstsq(As, y, rcond=None)
    return cs / scale


def _make_surrogate_dict(R, eps, vscale, terms, coefs, K_force, K_power, radial_force,
                         radial_power=None) -> dict:
    radial_power = radial_force if radial_power is None else radial_power
    return {
        "schema": SCHEMA,
        "status": "unfitted",
        "basis": {
            "form": ("F = e^{i gamma} (Gr + i Gi), P = P0; W = (vx + i vz) e^{-i gamma} = wp + i wq; "
                     "x = (omega R, wp, wq)/vscale; sigma = sqrt(|x|^2 + (eps/vscale)^2); "
                     "n = x/sigma; Gr, Gi = sum c * sigma^(2+j) n^alpha; "
                     "P0 = sum c * sigma^(3+j) n^alpha; term = [a, b, c, j] for n_u^a n_p^b n_q^c"),
            "parity": "Gr: a+b odd; Gi: a+b even; P0: a+b even (spin mirror)",
            "R": float(R), "eps": float(eps), "vscale": float(vscale),
            "K": int(max(K_force, K_power)), "K_force": int(K_force), "K_power": int(K_power),
            "radial_force": [int(j) for j in radial_force],
            "radial_power": [int(j) for j in radial_power],
            "terms": {c: [list(map(int, t)) for t in terms[c]] for c in COMPONENTS},
        },
        "coefficients": {c: [float(v) for v in coefs[c]] for c in COMPONENTS},
    }


def error_report(surr: CPSurrogate, omega, phase, vx, vz, fx, fz, power,
                 peak_force: float, peak_power: float, mask=None) -> dict:
    """RMS / worst errors in % of peak (force: vector magnitude; power: absolute)."""
    omega, phase, vx, vz, fx, fz, power = (np.asarray(a, float).ravel()
                                           for a in (omega, phase, vx, vz, fx, fz, power))
    if mask is not None:
        m = np.asarray(mask, bool).ravel()
        omega, phase, vx, vz, fx, fz, power = (a[m] for a in (omega, phase, vx, vz, fx, fz, power))
    sfx, sfz, sp = surr.numpy_eval(omega, phase, vx, vz)
    ef = np.hypot(sfx - fx, sfz - fz) / peak_force * 100.0
    ep = np.abs(sp - power) / peak_power * 100.0
    kf, kp = int(np.argmax(ef)), int(np.argmax(ep))
    # errors against the local level (floor 1 % of peak): what the low-power corners see
    rf = np.hypot(sfx - fx, sfz - fz) / np.maximum(np.hypot(fx, fz), 0.01 * peak_force) * 100.0
    rp = np.abs(sp - power) / np.maximum(np.abs(power), 0.01 * peak_power) * 100.0
    # breakdown: the descent-like (vortex-ring-prone) cone, where the free stream runs
    # along the ideal force direction d(gamma) at 0.05 < mu < 0.8 (mu = W.d / |u|)
    u, wp, wq = to_invariants(surr.R, omega, phase, vx, vz)
    mu = -wq / np.maximum(np.abs(u), 1e-9)
    vrs = (mu > 0.05) & (mu < 0.8)
    regions = {}
    for name, m in (("descent_cone", vrs), ("elsewhere", ~vrs)):
        if m.any():
            regions[name] = {"n": int(m.sum()),
                             "force_rms_pct": float(np.sqrt(np.mean(ef[m] ** 2))),
                             "force_worst_pct": float(ef[m].max()),
                             "power_rms_pct": float(np.sqrt(np.mean(ep[m] ** 2))),
                             "power_worst_pct": float(ep[m].max())}
    return {
        "n": int(omega.size),
        "force_rms_pct": float(np.sqrt(np.mean(ef ** 2))),
        "force_worst_pct": float(ef[kf]),
        "power_rms_pct": float(np.sqrt(np.mean(ep ** 2))),
        "power_worst_pct": float(ep[kp]),
        "force_relative_rms_pct": float(np.sqrt(np.mean(rf ** 2))), "force_relative_worst_pct": float(rf.max()),
        "power_relative_rms_pct": float(np.sqrt(np.mean(rp ** 2))), "power_relative_worst_pct": float(rp.max()),
        "relative_note": "relative errors: |error| / max(|reference|, 1 % of peak)",
        "force_worst_at": {"rpm": float(omega[kf] * 30 / np.pi), "phase_deg": float(np.degrees(phase[kf])),
                           "vx": float(vx[kf]), "vz": float(vz[kf])},
        "power_worst_at": {"rpm": float(omega[kp] * 30 / np.pi), "phase_deg": float(np.degrees(phase[kp])),
                           "vx": float(vx[kp]), "vz": float(vz[kp])},
        "regions": regions,
        "regions_note": ("descent_cone: free stream along the ideal force direction, "
                         "0.05 < (W . d)/|u| < 0.8 (vortex-ring-prone states)"),
    }


def _score(rep: dict, which: str) -> float:
    return max(rep[f"{which}_rms_pct"] / BOUNDS[f"{which}_rms_pct"],
               rep[f"{which}_worst_pct"] / BOUNDS[f"{which}_worst_pct"])


DEFAULT_RADIAL = ((0,), (0, 1), (-1, 0, 1))


def _as_list(x, scalar_types=(int, np.integer)):
    return [x] if isinstance(x, scalar_types) else list(x)


def fit_arrays(R: float, train: dict, val: dict | None, peak_force: float, peak_power: float,
               K_force: int | Sequence[int] = DEFAULT_K_RANGE,
               K_power: int | Sequence[int] = DEFAULT_K_RANGE,
               eps: float = DEFAULT_EPS, vscale: float | None = None,
               ridge: float = DEFAULT_RIDGE,
               radial: Sequence[int] | Sequence[Sequence[int]] = DEFAULT_RADIAL,
               weight_floor: float = 0.0, margin: float = 0.7,
               tolerance: float = 0.1, weight_peak: float = 0.0) -> tuple[CPSurrogate, dict]:
    """Fit on ``train`` (dict of arrays omega, phase, vx, vz, fx, fz, power), choose the
    basis on ``val``.

    Candidates are every degree ``K`` (in ``K_force`` / ``K_power``) combined with
    every radial-power set in ``radial`` (one tuple such as ``(0,)``, or a list of
    them); ``(0,)`` is the pure velocity^2 / velocity^3 form, ``(0, 1)`` adds
    sigma^(p+1) n^alpha terms, which absorb the Reynolds-number dependence of
    the section drag.  Force (Re G and Im G together) and power are chosen
    separately on ``val`` with score = max(RMS / RMS bound, worst / worst bound):
    the candidate with the fewest terms whose score is <= ``margin`` wins (keeps
    the CasADi graph small); if none qualifies, the candidate with the fewest
    terms whose score is within ``tolerance`` (relative) of the best score wins.
    ``weight_floor`` > 0 adds relative weighting 1 / max(|F_ref|, floor*peak)
    (0 = plain absolute least squares, which matches the %-of-peak metric);
    ``weight_peak`` adds weight_peak / peak to it, so that the high loads keep an absolute fit
    (the energy form's force: its error enters the power as (F_s - F_ref) . U).
    Returns the surrogate (status 'unfitted' until judged) and a selection log.
    """
    u, wp, wq, gr, gi = to_invariants(R, train["omega"], train["phase"], train["vx"], train["vz"],
                                      train["fx"], train["fz"])
    p = np.asarray(train["power"], float)
    if vscale is None:
        vscale = float(np.max(np.sqrt(u ** 2 + wp ** 2 + wq ** 2)))
    wf = wp_ = None
    if weight_floor > 0:
        wf = 1.0 / np.maximum(np.hypot(gr, gi), weight_floor * peak_force) + weight_peak / peak_force
        wp_ = 1.0 / np.maximum(np.abs(p), weight_floor * peak_power) + weight_peak / peak_power
    Kf_list, Kp_list = _as_list(K_force), _as_list(K_power)
    radial_list = [tuple(radial)] if all(isinstance(j, (int, np.integer)) for j in radial) \
        else [tuple(r) for r in radial]
    n_cand = max(len(Kf_list), len(Kp_list)) * len(radial_list)
    if val is None and n_cand > 1:
        raise ValueError("choosing the basis needs a validation set")
    if val is not None:
        vu, vwp, vwq, vgr, vgi = to_invariants(R, val["omega"], val["phase"], val["vx"], val["vz"],
                                               val["fx"], val["fz"])
        vp = np.asarray(val["power"], float)

    cache: dict = {}

    def fit_one(K, rad, comp):
        key = (K, rad, comp)
        if key not in cache:
            terms = invariant_terms(K, radial=rad)[comp]
            y, w = {"gr": (gr, wf), "gi": (gi, wf), "p": (p, wp_)}[comp]
            A = design_matrix(terms, _BASE_POWER[comp], u, wp, wq, eps, vscale)
            coef = solve_ridge(A, y, ridge, w)
            pred = None
            if val is not None:
                pred = design_matrix(terms, _BASE_POWER[comp], vu, vwp, vwq, eps, vscale) @ coef
            cache[key] = (terms, coef, pred)
        return cache[key]

    log: dict = {"force": {}, "power": {}}
    best: dict = {}
    for which, Ks in (("force", Kf_list), ("power", Kp_list)):
        comps = ("gr", "gi") if which == "force" else ("p",)
        cands = []
        for rad in radial_list:
            for K in Ks:
                if n_cand == 1 or val is None:
                    cands.append((0.0, 0, (K, rad)))
                    continue
                preds = [fit_one(K, rad, c)[2] for c in comps]
                if which == "force":
                    e = np.hypot(preds[0] - vgr, preds[1] - vgi) / peak_force * 100
                else:
                    e = np.abs(preds[0] - vp) / peak_power * 100
                nterms = sum(len(fit_one(K, rad, c)[0]) for c in comps)
                sc = max(np.sqrt(np.mean(e ** 2)) / BOUNDS[f"{which}_rms_pct"],
                         e.max() / BOUNDS[f"{which}_worst_pct"])
                log[which][f"K={K} radial={list(rad)}"] = {
                    "rms_pct": float(np.sqrt(np.mean(e ** 2))), "worst_pct": float(e.max()),
                    "score": float(sc), "terms": nterms}
                cands.append((float(sc), nterms, (K, rad)))
        # the most compact candidate that meets the bounds with margin; otherwise the
        # most compact one within `tolerance` of the best score
        good = [c for c in cands if c[0] <= margin]
        if not good:
            best_score = min(c[0] for c in cands)
            good = [c for c in cands if c[0] <= best_score * (1.0 + tolerance)]
        best[which] = min(good, key=lambda c: (c[1], c[0]))[2]
    (Kf, rf), (Kp, rp) = best["force"], best["power"]
    terms, coefs = {}, {}
    for comp, (K, rad) in (("gr", (Kf, rf)), ("gi", (Kf, rf)), ("p", (Kp, rp))):
        terms[comp], coefs[comp], _ = fit_one(K, rad, comp)
    d = _make_surrogate_dict(R, eps, vscale, terms, coefs, Kf, Kp, rf, rp)
    d["fit"] = {"ridge": ridge, "weight_floor": weight_floor, "weight_peak": weight_peak, "n_train": int(u.size),
                "n_val": int(0 if val is None else vu.size),
                "K_candidates_force": [int(k) for k in Kf_list],
                "K_candidates_power": [int(k) for k in Kp_list],
                "radial_candidates": [list(r) for r in radial_list],
                "selection": (f"fewest terms with max(RMS/RMS bound, worst/worst bound) <= {margin} on val; "
                              f"else fewest terms within {tolerance:.0%} of the best score"),
                "validation_by_candidate": log}
    return CPSurrogate(d), log


def judge(errors_heldout: dict) -> str:
    ok = all(errors_heldout[k] <= v for k, v in BOUNDS.items())
    return "ok" if ok else "failed"


def rotor_radius(rotor) -> float:
    """Rotor (pivot) radius from a rotor object or its parameter dictionary."""
    for key in ("radius", "R"):
        v = rotor.get(key) if isinstance(rotor, dict) else getattr(rotor, key, None)
        if v is not None:
            return float(v)
    raise KeyError("rotor has neither 'radius' nor 'R'")


def _with_energy_loss(surr: CPSurrogate, train: dict, peak_power: float, loss_kw: dict) -> CPSurrogate:
    """The force fit of ``surr`` with the energy form's power (its linear P0 dropped)."""
    d = dict(surr.data)
    d["basis"] = {**d["basis"], "power_form": "energy", "K_power": None, "radial_power": None,
                  "terms": {**d["basis"]["terms"], "p": []},
                  "loss_form": ("P = -(Gr wp + Gi wq) + L (= F.U + L, U = -V); L = D0 exp(n_u h) + "
                                "sigma^3 n_u^2 q^2, D0 = Gr(0,W) wp + Gi(0,W) wq; h = sum c n^alpha "
                                "(a+b odd); q = sum c sigma^j n^alpha (a+b even)")}
    d["coefficients"] = {**d["coefficients"], "p": []}
    loss = fit_loss(surr, train, peak_power, **loss_kw)  # uses the force only
    d["loss"] = {"terms": loss["terms"], "coefficients": loss["coefficients"]}
    d["fit"] = {**d["fit"], "loss": loss["fit"]}
    out = CPSurrogate(d)
    v_max = float(np.max(np.hypot(train["vx"], train["vz"])))
    d["energy_checks"] = {"stopped_rotor_drag_min_kg_m": stopped_rotor_drag_min(out, v_max),
                          "random_envelope": energy_violation(out, v_max=v_max)}
    return out


def fit_map(mapdata: dict, **kw) -> CPSurrogate:
    """Fit a surrogate to a map dictionary (see :func:`cyclo_ocp.propeller.map.load_map`).

    ``power_form`` "energy" (default): the force as :func:`fit_arrays` chooses it (weighted by
    :data:`ENERGY_FORCE_WEIGHT` unless ``weight_floor`` / ``weight_peak`` are given), the power as
    F . U + L with the loss L fitted by :func:`fit_loss` (keys of :data:`DEFAULT_LOSS`
    pass through); "direct": the linear P0 basis of :func:`fit_arrays`.

    Uses converged training points; K chosen on the validation set; errors on
    train, validation and held-out sets stored in ``data['errors']``; status
    'ok' if the held-out errors meet :data:`BOUNDS`, else 'failed'.
    """
    prov = mapdata["provenance"]
    R = rotor_radius(prov["rotor"])
    sets = {name: mapdata["sets"][name] for name in ("train", "val", "heldout")}
    conv = {k: np.asarray(v["converged"], bool) for k, v in sets.items()}
    sel = {k: {f: np.asarray(v[f])[conv[k]] for f in ("omega", "phase", "vx", "vz", "fx", "fz", "power")}
           for k, v in sets.items()}
    peak_force = float(prov["peaks"]["force_N"])
    peak_power = float(prov["peaks"]["power_W"])
    power_form = kw.pop("power_form", "energy")
    loss_kw = {k: kw.pop(k) for k in list(kw) if k in DEFAULT_LOSS}
    if power_form == "energy":
        kw.setdefault("K_power", 2)  # its linear P0 is dropped: no need to choose one
        for k, v in ENERGY_FORCE_WEIGHT.items():
            kw.setdefault(k, v)
    surr, _ = fit_arrays(R, sel["train"], sel["val"], peak_force, peak_power, **kw)
    if power_form == "energy":
        surr = _with_energy_loss(surr, sel["train"], peak_power, loss_kw)
    errors = {}
    for name, s in sel.items():
        errors[name] = error_report(surr, s["omega"], s["phase"], s["vx"], s["vz"], s["fx"],
                                    s["fz"], s["power"], peak_force, peak_power)
        errors[name]["n_not_converged_excluded"] = int((~conv[name]).sum())
    d = surr.data
    d["status"] = judge(errors["heldout"])
    d["errors"] = errors
    d["bounds_pct"] = dict(BOUNDS)
    d["peaks"] = {"force_N": peak_force, "power_W": peak_power}
    d["reference"] = prov["reference"]
    d["rotor"] = prov["rotor"]
    d["grid"] = prov["grid"]
    d["map"] = {"created": prov.get("created"), "build_time_s": prov.get("build_time_s"),
                "file_sha256": mapdata.get("file_sha256")}
    d["created"] = _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    try:
        from cyclo_ocp import __version__
        d["cyclo_ocp_version"] = __version__
    except Exception:  # pragma: no cover
        pass
    return CPSurrogate(d)


# --------------------------------------------------------------------------- energy form
def loss_terms(K: int, odd: bool, radial: Sequence[int] = (0,)) -> list[list[int]]:
    """Exponents ``[a, b, c, j]`` of degrees K-1 and K with a + b odd (``odd``) or even.

    Degree 0 is allowed (q's constant: the hover loss); on |n| = 1 degrees K-1 and K span
    all lower degrees of the same parity class, as in :func:`invariant_terms`.
    """
    out = []
    for j in radial:
        for d in sorted({max(K - 1, 0), K}):
            for a in range(d, -1, -1):
                for b in range(d - a, -1, -1):
                    if ((a + b) % 2 == 1) == odd:
                        out.append([a, b, d - a - b, int(j)])
    return out


def _loss_parts(surr: CPSurrogate, terms_h, terms_q, u, wp, wq):
    """D0 (W), n_u, sigma^3 n_u^2 and the h / q design matrices at the given points."""
    z = np.zeros(np.shape(u))
    gr0, gi0 = surr._component_numpy("gr", z, wp, wq), surr._component_numpy("gi", z, wp, wq)
    d0 = gr0 * wp + gi0 * wq
    vs = surr.vscale
    xu, xp, xq = u / vs, wp / vs, wq / vs
    sigma = np.sqrt(xu * xu + xp * xp + xq * xq + (surr.eps / vs) ** 2)
    nu = xu / sigma
    Ah = design_matrix(terms_h, 0, u, wp, wq, surr.eps, vs)
    Aq = design_matrix(terms_q, 0, u, wp, wq, surr.eps, vs)
    return d0, nu, sigma ** 3 * nu ** 2, Ah, Aq


def fit_loss(surr: CPSurrogate, train: dict, peak_power: float, K_h: int = DEFAULT_LOSS["K_h"],
             K_q: int = DEFAULT_LOSS["K_q"], radial_q: Sequence[int] = DEFAULT_LOSS["radial_q"],
             floor: float = DEFAULT_LOSS["floor"], peak_weight: float = DEFAULT_LOSS["peak_weight"],
             max_iter: int = 300, start: dict | None = None) -> dict:
    """Fit the energy form's loss L >= 0 to P_ref - F_s . U (F_s the fitted force) by
    Levenberg-Marquardt on the weighted errors w (P_s - P_ref) with
    w = 1 / max(|P_ref|, floor * peak) + peak_weight / peak.

    The relative part puts the low-power corners (trims, minimum-energy optima) on an equal
    footing with the peak; the floor keeps near-zero powers from dominating; the absolute part
    (``peak_weight``) keeps the worst error in % of peak inside the bounds at high power.
    ``start``: coefficients ``{h, q}`` to start from (default: h = 0 and q from a linear fit).
    Returns ``{"terms": {h, q}, "coefficients": {h, q}, "fit": {...}}``.
    """
    th, tq = loss_terms(K_h, True), loss_terms(K_q, False, radial_q)
    u, wp, wq = to_invariants(surr.R, train["omega"], train["phase"], train["vx"], train["vz"])
    gr, gi = surr._component_numpy("gr", u, wp, wq), surr._component_numpy("gi", u, wp, wq)
    p = np.asarray(train["power"], float)
    target = p + (gr * wp + gi * wq)           # P_ref - F_s . U
    w = 1.0 / np.maximum(np.abs(p), floor * peak_power) + peak_weight / peak_power
    d0, nu, S, Ah, Aq = _loss_parts(surr, th, tq, u, wp, wq)
    nh = Ah.shape[1]

    def model(c):
        e = d0 * np.exp(nu * (Ah @ c[:nh]))
        q = Aq @ c[nh:]
        L = e + S * q * q
        J = np.hstack([(e * nu)[:, None] * Ah, (2.0 * S * q)[:, None] * Aq])
        return w * (L - target), J * w[:, None]

    # start: h = 0, q from a linear fit of sqrt((target - D0) / (sigma^3 n_u^2)) where n_u is large
    m = nu ** 2 > 0.2
    root = np.sqrt(np.maximum(target - d0, 0.0)[m] / S[m])
    cq0, *_ = np.linalg.lstsq(Aq[m], root, rcond=None)
    c = np.concatenate([np.zeros(nh), cq0])
    if start is not None:
        c = np.concatenate([np.asarray(start["h"], float), np.asarray(start["q"], float)])
    r, J = model(c)
    cost, lam, it, gain = float(r @ r), 1e-3, 0, None
    for it in range(1, max_iter + 1):
        A, g = J.T @ J, J.T @ r
        D = np.where(np.diag(A) > 0, np.diag(A), 1.0)
        step_ok = False
        while lam < 1e10:
            cn = c + np.linalg.solve(A + lam * np.diag(D), -g)
            rn, Jn = model(cn)
            cost_n = float(rn @ rn)
            if cost_n < cost:
                step_ok, lam = True, max(lam / 3.0, 1e-12)
                break
            lam *= 4.0
        if not step_ok:
            gain = 0.0
            break
        gain = (cost - cost_n) / cost
        c, r, J, cost = cn, rn, Jn, cost_n
        if gain < 1e-10:
            break
    rel = r / w / np.maximum(np.abs(p), floor * peak_power) * 100.0
    return {"terms": {"h": th, "q": tq},
            "coefficients": {"h": [float(v) for v in c[:nh]], "q": [float(v) for v in c[nh:]]},
            "fit": {"K_h": int(K_h), "K_q": int(K_q), "radial_q": [int(j) for j in radial_q],
                    "floor_fraction_of_peak": float(floor), "peak_weight": float(peak_weight),
                    "iterations": int(it), "last_relative_gain": gain,
                    "train_relative_rms_pct": float(np.sqrt(np.mean(rel ** 2))),
                    "method": ("Levenberg-Marquardt on (P_s - P_ref) (1 / max(|P_ref|, floor peak) + "
                               "peak_weight / peak)")}}


def stopped_rotor_drag_min(surr: CPSurrogate, v_max: float, n_r: int = 60, n_theta: int = 721) -> float:
    """Smallest F(0, W) . V / |V|^3 (kg/m) of the fitted force on a polar grid |V| <= v_max.

    The energy form's P - F . U equals F . V at zero rpm, so the energy balance there is a
    property of the force fit: the stopped rotor's force must have a drag component.
    """
    r = np.linspace(v_max / n_r, v_max, n_r)
    th = np.linspace(0.0, 2.0 * np.pi, n_theta)
    R_, T_ = np.meshgrid(r, th)
    wp, wq = (R_ * np.cos(T_)).ravel(), (R_ * np.sin(T_)).ravel()
    z = np.zeros(wp.shape)
    d0 = surr._component_numpy("gr", z, wp, wq) * wp + surr._component_numpy("gi", z, wp, wq) * wq
    return float(np.min(d0 / np.hypot(wp, wq) ** 3))


def energy_violation(surr: CPSurrogate, n: int = 20000, rpm_max: float = 350.0, v_max: float = 2.5,
                     seed: int = 0) -> dict:
    """P - F . U over ``n`` uniform random points of the envelope (rpm either sense, any phase,
    inflow uniform in the disc |V| <= v_max): the fraction below zero and the worst (W)."""
    rng = np.random.default_rng(seed)
    om = rng.uniform(-rpm_max, rpm_max, n) * np.pi / 30.0
    ph = rng.uniform(0.0, 2.0 * np.pi, n)
    rad, ang = v_max * np.sqrt(rng.uniform(0.0, 1.0, n)), rng.uniform(0.0, 2.0 * np.pi, n)
    vx, vz = rad * np.cos(ang), rad * np.sin(ang)
    fx, fz, p = surr.numpy_eval(om, ph, vx, vz)
    slack = p + (fx * vx + fz * vz)            # P - F . U with U = -V
    k = int(np.argmin(slack))
    return {"n": n, "fraction_negative": float(np.mean(slack < 0.0)), "worst_W": float(slack[k]),
            "worst_at": {"rpm": float(om[k] * 30 / np.pi), "phase_deg": float(np.degrees(ph[k])),
                         "vx": float(vx[k]), "vz": float(vz[k])}}


# --------------------------------------------------------------------------- synthetic
def synthetic_reference(R: float, omega, phase, vx, vz):
    """A smooth non-polynomial CP-like map with the exact symmetries (a), (b), (c).

    Used to test the fit machinery independently of the reference model.  Forces
    scale like velocity^2 and power like velocity^3; power vanishes at zero blade speed.
    Returns (fx, fz, power).
    """
    omega, phase, vx, vz = np.broadcast_arrays(*(np.asarray(a, float) for a in (omega, phase, vx, vz)))
    wp, wq, c, s = rotate_in(phase, vx, vz)
    u = omega * R

    def H(u, wp, wq):
        r2 = u * u + wp * wp + wq * wq
        r = np.sqrt(r2) + 1e-300
        nu, npp, nq = u / r, wp / r, wq / r
        h = ((-1.0j * (0.9 + 0.25 * nq - 0.3 * npp ** 2) + 0.2 * nu + 0.35 * npp
              + 0.15j * nu * npp + 0.1 * nu * nq) * np.exp(0.35 * nu - 0.25 * nq + 0.2j * npp))
        return r2 * h

    def Q(u, wp, wq):
        r2 = u * u + wp * wp + wq * wq
        r = np.sqrt(r2) + 1e-300
        nu, npp, nq = u / r, wp / r, wq / r
        # power = torque x omega: it vanishes with the blade speed at any inflow
        return r2 * r * nu * (0.5 + 0.6 * nu + 0.25 * npp + 0.3 * nq ** 2 - 0.2 * nu * npp
                              + 0.1 * nq) * np.exp(0.3 * nq)

    G = 0.5 * (H(u, wp, wq) - np.conj(H(-u, -wp, wq)))
    P = 0.5 * (Q(u, wp, wq) + Q(-u, -wp, wq))
    F = (c + 1j * s) * G
    return F.real, F.imag, P
