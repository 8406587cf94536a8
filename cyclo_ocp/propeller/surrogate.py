"""Smooth CasADi surrogate of the cycloidal-propeller (CP) force and power map.

Conventions (shared with :mod:`cyclo_ocp.propeller.reference`): rotor frame is
the body x-z plane (x forward, z down), rotor axis body +y; ``omega`` is the
signed spin rate (rad/s, > 0 right-handed about +y); ``phase`` is gamma (rad),
ideal hover force direction (sin gamma, -cos gamma); ``(vx, vz)`` is the
free-stream fluid velocity relative to the hub in rotor axes.  Outputs are the
mean force ``(fx, fz)`` (N) on the rotor and the shaft power (W).

Form
----
In complex notation V = vx + i vz, F = fx + i fz, the rotational symmetry
F(omega, gamma + psi, e^{i psi} V) = e^{i psi} F(omega, gamma, V) lets us write

    W = V e^{-i gamma} = wp + i wq,      F = e^{i gamma} G(u, wp, wq),
    P = P0(u, wp, wq),                   u = omega R,

which makes the rotational symmetry and the 2 pi periodicity in gamma exact.
The spin mirror F(-omega, gamma, V) = conj F(omega, pi - gamma, conj V) becomes
G(-u, wp, wq) = -conj G(u, -wp, wq) and P0(-u, wp, wq) = P0(u, -wp, wq); in
monomials u^a wp^b wq^c this allows a + b odd in Re G, a + b even in Im G and
in P0.  With x = (u, wp, wq) / vscale, sigma = sqrt(|x|^2 + (eps/vscale)^2)
and n = x / sigma, the basis functions are

    force:  sigma^(2 + j) n^alpha = m_alpha(x) sigma^(2 + j - |alpha|)
    power:  sigma^(3 + j) n^alpha = m_alpha(x) sigma^(3 + j - |alpha|)

(``j`` an optional extra radial power, 0 by default), i.e. forces scale like
velocity^2 and power like velocity^3 away from the origin.  Every term used has
|alpha| >= 1, so all outputs vanish exactly at omega = 0, V = 0; with eps > 0
everything is C-infinity.  Only +, *, /, sqrt, sin and cos appear in the
CasADi graph (no if_else / fabs / fmax / atan2).

Energy form (``basis.power_form: energy``, the shipped fit)
-----------------------------------------------------------
The shaft power is written as the power the force does on the flow plus a loss that cannot
be negative.  With U = -V the hub's velocity through the water, F . U = -(Re G wp + Im G wq)
(rotation invariant), and

    P = F . U + L,    L = D0(W) exp(n_u h(n)) + sigma^3 n_u^2 q(n, sigma)^2,
    D0(W) = F(0, W) . V   (the surrogate's own force on the stopped rotor, times V),

with h = sum c n^alpha (a + b odd) and q = sum c sigma^j n^alpha (a + b even).  Both terms of
L are >= 0 wherever D0 >= 0, so P >= F . U holds at every point, not only at fit points; at
zero blade speed (n_u = 0) L = D0 exactly, so P = 0 there (torque x omega) and the energy
balance of a stopped rotor, P - F . U = F . V >= 0, is the drag of the fitted force itself
(checked on a dense grid by the fit, :func:`cyclo_ocp.propeller.fit.stopped_rotor_drag_min`).
The mirror parity holds term by term (n_u h and q^2 are even under (u, wp) -> (-u, -wp)).
``power_form: direct`` (older files) is the linear P0 basis below.

Usage::

    from cyclo_ocp.propeller.surrogate import load_surrogate
    cp = load_surrogate()                       # shipped cp_surrogate_energy.json (cached)
    fx, fz, P = cp.casadi_eval(omega, phase, vx, vz)   # SX in -> SX out, MX -> MX, float -> float
    fx, fz, P = cp.numpy_eval(omega_arr, phase_arr, vx_arr, vz_arr)
    f = cp.function                             # casadi.Function (omega, phase, vx, vz) -> (fx, fz, power)

Regenerate the coefficients with ``python -m cyclo_ocp.propeller map`` then
``python -m cyclo_ocp.propeller fit``; the JSON records the hash of the
reference-model source it was fitted to (checked by the tests).
"""

from __future__ import annotations

import json
import os
import time
from functools import lru_cache
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .loss_jet import _powers, _radial_powers, loss_jet, poly_jet

__all__ = [
    "CPSurrogate",
    "load_surrogate",
    "default_surrogate_path",
    "surrogate_path",
    "invariant_terms",
    "bench_surrogate",
    "SCHEMA",
]

SCHEMA = "cyclo_ocp.cp_surrogate/1"
COMPONENTS = ("gr", "gi", "p")  # Re G, Im G (force, N), P0 (power, W)
_BASE_POWER = {"gr": 2, "gi": 2, "p": 3}

_DATA_DIR = Path(__file__).resolve().parent.parent / "data" / "propeller"


# the shipped fits by power form: "energy" (P = F . U + L, L >= 0: never more work on the water
# than the shaft gives, docs/propeller_reference.md; the default) and "direct" (P fitted on its
# own basis: the former default, kept to compare against; it breaks P >= F . U at 0.4 % of the
# envelope)
SURROGATE_FILES = {"direct": "cp_surrogate.json", "energy": "cp_surrogate_energy.json"}
SURROGATE_ENV = "CYCLO_OCP_CP_SURROGATE"


def surrogate_path(power_form: str) -> Path:
    """Path of the shipped coefficient file of ``power_form`` ("direct" or "energy")."""
    return _DATA_DIR / SURROGATE_FILES[power_form]


def default_surrogate_path() -> Path:
    """The coefficient file every model uses: ``cyclo_ocp/data/propeller/cp_surrogate_energy.json``
    (the energy form), unless the environment variable ``CYCLO_OCP_CP_SURROGATE`` names a
    power form ("direct") or a file; read once per process, before the first model is built."""
    choice = os.environ.get(SURROGATE_ENV, "energy")
    if choice in SURROGATE_FILES:
        return surrogate_path(choice)
    if not Path(choice).is_file():
        from ..spec.errors import ProblemError   # a bad environment is bad input: one line, exit 2

        raise ProblemError("environment", SURROGATE_ENV, f"{choice!r} is neither a power form "
                           f"({', '.join(SURROGATE_FILES)}) nor a coefficient file")
    return Path(choice)


# --------------------------------------------------------------------------- basis
def _parity_ok(comp: str, a: int, b: int) -> bool:
    odd = (a + b) % 2 == 1
    return odd if comp == "gr" else not odd


def invariant_terms(K: int, degrees: Sequence[int] | None = None,
                    radial: Sequence[int] = (0,)) -> dict[str, list[list[int]]]:
    """Exponent lists ``[a, b, c, j]`` per component allowed by the spin-mirror parity.

    By default only the monomial degrees ``K - 1`` and ``K`` are used: on the
    unit sphere ``|n| = 1`` these span all polynomials of degree <= K (multiplying
    by |n|^2 = 1 raises the degree by two without changing the parity of a + b),
    so lower degrees would only add near-collinear columns.
    """
    if K < 1:
        raise ValueError("K must be >= 1")
    if degrees is None:
        degrees = sorted({max(K - 1, 1), K})
    terms: dict[str, list[list[int]]] = {c: [] for c in COMPONENTS}
    for comp in COMPONENTS:
        for j in radial:
            for d in degrees:
                if d < 1:
                    raise ValueError("monomial degrees must be >= 1 (outputs must vanish at rest)")
                for a in range(d, -1, -1):
                    for b in range(d - a, -1, -1):
                        c = d - a - b
                        # shaft power is torque x omega: every power term carries a factor
                        # n_u (blade speed), so a stopped rotor draws none at any inflow
                        if _parity_ok(comp, a, b) and (comp != "p" or a >= 1):
                            terms[comp].append([a, b, c, int(j)])
    return terms


def basis_columns(terms: list[list[int]], base_power: int, u, wp, wq, eps: float,
                  vscale: float, sqrt=np.sqrt) -> list:
    """Basis functions for one component, as a list (numpy arrays or CasADi expressions)."""
    xu, xp, xq = u / vscale, wp / vscale, wq / vscale
    e2 = (eps / vscale) ** 2
    sigma = sqrt(xu * xu + xp * xp + xq * xq + e2)
    inv = 1.0 / sigma
    nu, npp, nq = xu * inv, xp * inv, xq * inv
    if not terms:
        return []
    amax = max(t[0] for t in terms)
    bmax = max(t[1] for t in terms)
    cmax = max(t[2] for t in terms)
    pu, pp, pq = _powers(nu, amax), _powers(npp, bmax), _powers(nq, cmax)
    rad_cache: dict[int, Any] = {}

    def radial(p: int):
        if p not in rad_cache:
            if p == 0:
                rad_cache[p] = 1.0
            elif p > 0:
                r = sigma
                for _ in range(p - 1):
                    r = r * sigma
                rad_cache[p] = r
            else:
                r = inv
                for _ in range(-p - 1):
                    r = r * inv
                rad_cache[p] = r
        return rad_cache[p]

    cols = []
    for a, b, c, j in terms:
        m = pu[a] * pp[b] * pq[c]
        cols.append(radial(base_power + j) * m)
    return cols


def rotate_in(phase, vx, vz, cos=np.cos, sin=np.sin):
    """W = V e^{-i gamma}: returns (wp, wq, cos gamma, sin gamma)."""
    c, s = cos(phase), sin(phase)
    return c * vx + s * vz, c * vz - s * vx, c, s


# --------------------------------------------------------------------------- surrogate
class CPSurrogate:
    """Fitted smooth CP map.  Build from the JSON dictionary (see :func:`load_surrogate`)."""

    def __init__(self, data: dict):
        self.data = data
        basis = data["basis"]
        self.R = float(basis["R"])
        self.eps = float(basis["eps"])
        self.vscale = float(basis["vscale"])
        self.K = int(basis["K"])
        self.terms = {c: [list(map(int, t)) for t in basis["terms"][c]] for c in COMPONENTS}
        self.coef = {c: np.asarray(data["coefficients"][c], dtype=float) for c in COMPONENTS}
        for c in COMPONENTS:
            if len(self.coef[c]) != len(self.terms[c]):
                raise ValueError(f"surrogate: {c}: {len(self.coef[c])} coefficients for "
                                 f"{len(self.terms[c])} terms")
        self.power_form = basis.get("power_form", "direct")
        self.loss_terms, self.loss_coef = {}, {}
        if self.power_form == "energy":
            loss = data["loss"]
            self.loss_terms = {k: [list(map(int, t)) for t in loss["terms"][k]] for k in ("h", "q")}
            self.loss_coef = {k: np.asarray(loss["coefficients"][k], dtype=float) for k in ("h", "q")}
        elif self.power_form != "direct":
            raise ValueError(f"surrogate: unknown power_form {self.power_form!r}")
        self.status = data.get("status", "unknown")
        self._function = None
        self._structured = None

    # ---------------------------------------------------------------- invariants
    def invariants_numpy(self, u, wp, wq):
        """(Re G, Im G, P0) at blade speed u (m/s) and phase-frame inflow (wp, wq) (m/s)."""
        u, wp, wq = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (u, wp, wq)))
        out = [self._component_numpy(comp, u, wp, wq) for comp in COMPONENTS]
        if self.power_form == "energy":
            # the stopped rotor's force through the same sums (bit-identical to u = 0 above)
            z = np.zeros(u.shape)
            d0 = self._component_numpy("gr", z, wp, wq) * wp + self._component_numpy("gi", z, wp, wq) * wq
            out[2] = -(out[0] * wp + out[1] * wq) + self.loss(u, wp, wq, d0)
        return tuple(out)

    def _component_numpy(self, comp, u, wp, wq):
        cols = basis_columns(self.terms[comp], _BASE_POWER[comp], u, wp, wq, self.eps, self.vscale)
        acc = np.zeros(u.shape)
        for ck, col in zip(self.coef[comp], cols):
            acc = acc + ck * col
        return acc

    def loss(self, u, wp, wq, d0, sqrt=np.sqrt, exp=np.exp):
        """Energy form: L = D0 exp(n_u h) + sigma^3 n_u^2 q^2 >= 0 (W), numpy or CasADi.

        ``d0`` is F(0, W) . V, the stopped rotor's drag power (W).
        """
        xu, xp, xq = u / self.vscale, wp / self.vscale, wq / self.vscale
        sigma = sqrt(xu * xu + xp * xp + xq * xq + (self.eps / self.vscale) ** 2)
        nu = xu / sigma
        parts = {}
        for k in ("h", "q"):
            cols = basis_columns(self.loss_terms[k], 0, u, wp, wq, self.eps, self.vscale, sqrt=sqrt)
            acc = 0.0
            for ck, col in zip(self.loss_coef[k], cols):
                if ck != 0.0:
                    acc = acc + float(ck) * col
            parts[k] = acc
        q = parts["q"]
        return d0 * exp(nu * parts["h"]) + sigma * sigma * sigma * nu * nu * q * q

    def _invariants_casadi(self, u, wp, wq, _force_only: bool = False):
        """Compact symbolic evaluation: monomials shared between components and
        radial powers, one dot product per (component, radial power). ``_force_only``:
        the energy form's power is left out (third output meaningless)."""
        import casadi as ca
        xu, xp, xq = u / self.vscale, wp / self.vscale, wq / self.vscale
        e2 = (self.eps / self.vscale) ** 2
        sigma = ca.sqrt(xu * xu + xp * xp + xq * xq + e2)
        inv = 1.0 / sigma
        nu, npp, nq = xu * inv, xp * inv, xq * inv
        allt = [t for c in COMPONENTS for t in self.terms[c]]
        pu = _powers(nu, max(t[0] for t in allt))
        pp = _powers(npp, max(t[1] for t in allt))
        pq = _powers(nq, max(t[2] for t in allt))
        ab_cache: dict = {}
        mono_cache: dict = {}

        def mono(a, b, c):
            key = (a, b, c)
            if key not in mono_cache:
                if (a, b) not in ab_cache:
                    ab_cache[(a, b)] = pu[a] * pp[b] if a and b else (pu[a] if b == 0 else pp[b])
                ab = ab_cache[(a, b)]
                mono_cache[key] = ab * pq[c] if c else ab
            return mono_cache[key]

        radial = _radial_powers(sigma, inv)

        out = []
        for comp in COMPONENTS:
            groups: dict[int, Any] = {}
            for ck, (a, b, c, j) in zip(self.coef[comp], self.terms[comp]):
                if ck != 0.0:
                    groups[j] = groups.get(j, 0.0) + float(ck) * mono(a, b, c)
            acc = 0.0
            for j, g in sorted(groups.items()):
                acc = acc + radial(_BASE_POWER[comp] + j) * g
            out.append(acc)
        if self.power_form == "energy" and not _force_only:
            gr0, gi0, _ = self._invariants_casadi(0.0, wp, wq, _force_only=True)
            out[2] = -(out[0] * wp + out[1] * wq) + self.loss(u, wp, wq, gr0 * wp + gi0 * wq, ca.sqrt, ca.exp)
        return tuple(out)

    def _weighted_hessian_casadi(self, y, gbar, J=None):
        """sum_k gbar_k d2 G_k / dy2 (3x3 SX): the polynomial parts written out, the energy
        form's P = -(Re G wp + Im G wq) + L by the product rule around them (L's own jet,
        :func:`cyclo_ocp.propeller.loss_jet.loss_jet`).

        ``J``: the 3x3 Jacobian dG/dy if the caller has it (its first two rows are the force
        gradients the product rule needs); otherwise they are taken by AD here.
        """
        if self.power_form != "energy":
            return self._weighted_hessian_poly(y, gbar)
        import casadi as ca
        g2 = gbar[2]
        H = self._weighted_hessian_poly(y, [gbar[0] - g2 * y[1], gbar[1] - g2 * y[2], 0.0])
        if J is None:
            gr, gi, _ = self._invariants_casadi(y[0], y[1], y[2], _force_only=True)
            jr, ji = ca.gradient(gr, y), ca.gradient(gi, y)
        else:
            jr, ji = J[0, :].T, J[1, :].T
        e1, e2 = ca.DM([0.0, 1.0, 0.0]), ca.DM([0.0, 0.0, 1.0])
        cross = jr @ e1.T + e1 @ jr.T + ji @ e2.T + e2 @ ji.T
        return H - g2 * cross + g2 * loss_jet(self, y, 2)[2]  # L's Hessian written out

    def _weighted_hessian_poly(self, y, gbar):
        """sum_k gbar_k d2 G_k / dy2 (3x3 SX) of the polynomial components, written out
        instead of AD (:func:`cyclo_ocp.propeller.loss_jet.poly_jet`: per (component, radial
        power) ten dot products over the shared monomials, chained to x = y / vscale through
        sigma and n = x / sigma). About a third of the instructions of CasADi's
        forward-over-reverse Hessian of the same expression.
        """
        vs = self.vscale
        x = [y[0] / vs, y[1] / vs, y[2] / vs]
        parts = [(self.terms[c], self.coef[c], _BASE_POWER[c], gbar[k]) for k, c in enumerate(COMPONENTS)
                 if not (isinstance(gbar[k], float) and gbar[k] == 0.0)]
        return poly_jet(x, (self.eps / vs) ** 2, parts, 2)[2] / (vs * vs)

    # ---------------------------------------------------------------- numpy
    def numpy_eval(self, omega, phase, vx, vz):
        """Vectorised evaluation: arrays (fx N, fz N, power W), broadcast over the inputs."""
        omega, phase, vx, vz = np.broadcast_arrays(
            *(np.asarray(x, dtype=float) for x in (omega, phase, vx, vz)))
        wp, wq, c, s = rotate_in(phase, vx, vz)
        gr, gi, p = self.invariants_numpy(omega * self.R, wp, wq)
        return c * gr - s * gi, s * gr + c * gi, p

    # ---------------------------------------------------------------- casadi
    def _build_expr(self, omega, phase, vx, vz):
        import casadi as ca
        wp, wq, c, s = rotate_in(phase, vx, vz, cos=ca.cos, sin=ca.sin)
        gr, gi, p = self._invariants_casadi(omega * self.R, wp, wq)
        return c * gr - s * gi, s * gr + c * gi, p

    @property
    def function(self):
        """``casadi.Function('cp_surrogate', [omega, phase, vx, vz], [fx, fz, power])`` (SX, scalar)."""
        if self._function is None:
            import casadi as ca
            sym = [ca.SX.sym(n) for n in ("omega", "phase", "vx", "vz")]
            out = self._build_expr(*sym)
            self._function = ca.Function("cp_surrogate", sym, list(out),
                                         ["omega", "phase", "vx", "vz"], ["fx", "fz", "power"])
        return self._function

    # ---------------------------------------------------------------- structured derivatives
    def _structured_functions(self) -> dict:
        """CasADi functions of the structured path, built once per surrogate.

        ``gj``: (u, wp, wq) -> (G, dG/d(u, wp, wq)), the invariants and their 3x3 Jacobian
        (reverse mode, one sweep per component, sharing the monomials and radial powers);
        ``w``: (u, wp, wq, gbar) -> the six entries of sum_k gbar_k d2 G_k; ``call``: the
        call node ``cp_g(y, J, g, D) -> g`` that carries the derivatives (see
        :meth:`casadi_eval_structured`).
        """
        if getattr(self, "_structured", None) is None:
            self._structured = _build_structured(self)
        return self._structured

    def invariants_with_jacobian(self):
        """CasADi function ``z = (omega, wp, wq) -> (G, dG/dz)`` of one rotor at phase 0.

        ``omega`` [rad/s], ``(wp, wq)`` the inflow in the phase frame [m/s]; ``G`` is
        (Re G, Im G, P0) [N, N, W] and ``dG/dz`` its 3x3 Jacobian. It is the structured
        path's own ``gj`` (shared monomials, one reverse sweep per component) with the
        blade-speed column scaled by R, so the MPC's chain rule and the OCP's call node
        evaluate the same compiled code path.
        """
        import casadi as ca
        fs = self._structured_functions()
        z = ca.SX.sym("z", 3)
        g, J = fs["gj"](ca.vertcat(z[0] * self.R, z[1], z[2]))
        J = ca.horzcat(J[:, 0] * self.R, J[:, 1:])
        return ca.Function("cp_g3", [z], [g, J], ["z"], ["g", "dg_dz"])

    def casadi_eval_structured(self, omega, phase, vx, vz):
        """(fx, fz, power) for SX inputs, with derivatives taken through G's three inputs.

        Same values as :meth:`casadi_eval`. The invariants G(u, wp, wq) and their 3x3
        Jacobian J are evaluated once in the expression graph (monomials and radial powers
        shared); G enters through a non-inlined call node ``cp_g(y, J, G, D) -> G`` whose
        derivative functions are given explicitly (chain rule through y = (u, wp, wq)):

        - forward:  dG = J dy                             (9 multiply-adds per direction)
        - reverse:  ybar = J^T gbar, and W = sum_k gbar_k d2G_k/dy2 once per sweep
        - forward over reverse (Hessians):  d ybar = W dy + J^T d gbar

        so CasADi's AD of a model built on it never differentiates the expanded terms
        (722 force terms in the shipped fit) once per direction. ``D`` is a constant dummy input whose
        adjoint slot carries W to the forward-over-reverse function (its adjoint is
        discarded: D is a constant).
        Exact to second order; every other derivative CasADi may ask for (forward over
        forward, reverse over reverse, several directions at once from MX) is generated from
        the bodies of these functions and is exact too, only not structured. The rotation
        e^{i gamma} and the map to y stay in the caller's graph.

        MX inputs and plain numbers fall back to :meth:`casadi_eval`.
        """
        import casadi as ca
        args = (omega, phase, vx, vz)
        if not any(isinstance(a, ca.SX) for a in args):
            return self.casadi_eval(*args)
        shapes = {a.shape for a in args if isinstance(a, ca.SX)}
        if shapes != {(1, 1)}:  # element-wise
            shape = max(shapes, key=lambda sh: sh[0] * sh[1])
            full = [a if isinstance(a, ca.SX) and a.shape == shape else ca.SX(ca.DM.ones(*shape)) * a
                    for a in args]
            outs = [[], [], []]
            for k in range(shape[0] * shape[1]):
                r = self.casadi_eval_structured(*[ca.vec(a)[k] for a in full])
                for o, v in zip(outs, r):
                    o.append(v)
            return tuple(ca.reshape(ca.vertcat(*o), shape[0], shape[1]) for o in outs)
        fs = self._structured_functions()
        wp, wq, c, s = rotate_in(phase, vx, vz, cos=ca.cos, sin=ca.sin)
        y = ca.vertcat(omega * self.R, wp, wq)
        g, J = fs["gj"](y)
        g = fs["call"](y, J, g, ca.DM.zeros(6))
        return c * g[0] - s * g[1], s * g[0] + c * g[1], g[2]

    def casadi_eval(self, omega, phase, vx, vz):
        """(fx, fz, power) as CasADi expressions.

        SX inputs give SX expressions (the graph is inlined), MX inputs give MX
        expressions (a call node of :attr:`function`), plain numbers give floats.
        Non-scalar inputs of equal shape are evaluated element-wise.
        """
        import casadi as ca
        args = (omega, phase, vx, vz)
        if all(isinstance(a, (int, float, np.floating, np.integer)) for a in args):
            res = self.function(*[float(a) for a in args])
            return tuple(float(r) for r in res)
        if any(isinstance(a, ca.SX) for a in args):
            # inline the expression directly (works for any SX shape)
            return self._build_expr(*args)
        f = self.function
        shapes = {ca.DM(a).shape if not isinstance(a, (ca.MX, ca.SX)) else a.shape for a in args}
        shapes.discard((1, 1))
        if len(shapes) > 1:
            raise ValueError("casadi_eval: inputs must be scalars or of one common shape")
        if shapes:
            shape = shapes.pop()
            n = shape[0] * shape[1]
            fm = f.map(n)
            flat = [ca.repmat(a, 1, n) if (not hasattr(a, "shape") or a.shape == (1, 1))
                    else ca.reshape(a, 1, n) for a in args]
            res = fm(*flat)
            return tuple(ca.reshape(r, shape[0], shape[1]) for r in res)
        return tuple(f(*args))

    # ---------------------------------------------------------------- misc
    def to_dict(self) -> dict:
        return self.data

    def save(self, path: str | os.PathLike) -> None:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w") as fh:
            json.dump(self.data, fh, indent=1)
            fh.write("\n")

    def __repr__(self) -> str:
        n = sum(len(self.terms[c]) for c in COMPONENTS)
        return f"CPSurrogate(K={self.K}, terms={n}, R={self.R}, status={self.status!r})"


def _pack_sym(W):
    """Six entries (lower triangle, column-major) of a symmetric 3x3 matrix."""
    import casadi as ca
    return ca.vertcat(W[0, 0], W[1, 0], W[2, 0], W[1, 1], W[2, 1], W[2, 2])


def _unpack_sym(w):
    import casadi as ca
    return ca.vertcat(ca.horzcat(w[0], w[1], w[2]), ca.horzcat(w[1], w[3], w[4]),
                      ca.horzcat(w[2], w[4], w[5]))


def _build_structured(sur: "CPSurrogate") -> dict:
    """The CasADi functions of :meth:`CPSurrogate.casadi_eval_structured`.

    Naming follows CasADi's derivative convention (``fwd1_<f>``, ``adj1_<f>``,
    ``fwd1_adj1_<f>``) so that the functions given in the ``cache`` option are the ones
    CasADi's AD calls. Inputs that a derivative function does not need are declared
    structurally empty, so CasADi passes nothing (and computes nothing) for them.
    """
    import hashlib

    import casadi as ca
    tag = hashlib.sha1(json.dumps(sur.data["coefficients"], sort_keys=True).encode()).hexdigest()[:8]
    name = f"cp_g_{tag}"
    ys = ca.SX.sym("y", 3)
    if sur.power_form == "energy":
        # P = -(Re G wp + Im G wq) + L: its gradient by the product rule around the force rows
        # and L's written-out gradient (reverse AD of P would sweep the whole force a third time)
        gr, gi, _ = sur._invariants_casadi(ys[0], ys[1], ys[2], _force_only=True)
        jr, ji = ca.gradient(gr, ys), ca.gradient(gi, ys)
        lv, lg, _ = loss_jet(sur, ys, 1)
        jp = -(ys[1] * jr + ys[2] * ji) - ca.vertcat(0, gr, gi) + lg
        g = ca.vertcat(gr, gi, -(gr * ys[1] + gi * ys[2]) + lv)
        J = ca.vertcat(jr.T, ji.T, jp.T)
    else:
        g = ca.vertcat(*sur._invariants_casadi(ys[0], ys[1], ys[2]))
        J = ca.vertcat(*[ca.gradient(g[k], ys).T for k in range(3)])  # one reverse sweep per component
    gj = ca.Function(f"cp_gj_{tag}", [ys], [g, J], ["y"], ["g", "J"], {"cse": True})
    gb = ca.SX.sym("gbar", 3)
    Js = ca.SX.sym("J", 3, 3)
    W = sur._weighted_hessian_casadi(ys, gb, Js)  # written out (a third of the AD instructions)
    wfun = ca.Function(f"cp_w_{tag}", [ys, Js, gb], [_pack_sym(W)], ["y", "J", "gbar"], ["w"], {"cse": True})

    def E(n):  # structurally empty input: CasADi passes nothing for it
        return ca.SX.sym("unused", ca.Sparsity(n, 1))

    y, Jm, yd, gbd, wn = (ca.SX.sym("y", 3), ca.SX.sym("J", 3, 3), ca.SX.sym("y_dot", 3),
                          ca.SX.sym("gbar_dot", 3), ca.SX.sym("w", 6))
    # inputs of cp_g: y (3), J (3x3), g (3), D (6); output g (3)
    fwd = ca.Function(f"fwd1_{name}", [y, Jm, E(3), E(6), E(3), yd, E(9), E(3), E(6)], [Jm @ yd])
    fwd_adj = ca.Function(
        f"fwd1_adj1_{name}",
        [y, Jm, E(3), E(6), E(3), gb, E(3), E(9), E(3), wn, yd, E(9), E(3), E(6), E(3), gbd],
        [_unpack_sym(wn) @ yd + Jm.T @ gbd, ca.SX(9, 1), ca.SX(3, 1), ca.SX.zeros(6)])
    adj = ca.Function(f"adj1_{name}", [y, Jm, E(3), E(6), E(3), gb],
                      [Jm.T @ gb, ca.SX(9, 1), ca.SX(3, 1), wfun(y, Jm, gb)],
                      {"cache": {f"fwd1_adj1_{name}": fwd_adj}})
    gv, D = ca.SX.sym("g", 3), ca.SX.sym("D", 6)
    call = ca.Function(name, [y, Jm, gv, D], [gv], ["y", "J", "g_in", "D"], ["g"],
                       {"never_inline": True,
                        "cache": {f"fwd1_{name}": fwd, f"adj1_{name}": adj}})
    return {"gj": gj, "w": wfun, "call": call, "fwd": fwd, "adj": adj, "fwd_adj": fwd_adj}


@lru_cache(maxsize=8)
def _load_cached(path: str, mtime_ns: int) -> CPSurrogate:
    with open(path) as fh:
        data = json.load(fh)
    if data.get("schema") != SCHEMA:
        raise ValueError(f"{path}: not a CP surrogate file (schema {data.get('schema')!r})")
    return CPSurrogate(data)


def load_surrogate(path: str | os.PathLike | None = None) -> CPSurrogate:
    """Load (and cache, keyed by path and modification time) a surrogate JSON file.

    ``path=None`` reads :func:`default_surrogate_path` (the shipped energy form).
    """
    p = Path(path) if path is not None else default_surrogate_path()
    p = p.resolve()
    return _load_cached(str(p), p.stat().st_mtime_ns)


# --------------------------------------------------------------------------- benchmark
def bench_surrogate(surrogate: CPSurrogate | None = None, n_cp: int = 4,
                    repeats: int = 2000, seed: int = 0) -> dict:
    """Cost of one evaluation, and of one evaluation + full Jacobian, for ``n_cp`` CPs.

    Inputs are (omega, phase, vx, vz) for each CP (4 n_cp), outputs (fx, fz, P)
    per CP (3 n_cp).  Times are medians over ``repeats`` calls of the compiled-in
    CasADi virtual machine (SX), in microseconds.
    """
    import casadi as ca
    s = surrogate if surrogate is not None else load_surrogate()
    om, ph, vx, vz = (ca.SX.sym(n, n_cp) for n in ("omega", "phase", "vx", "vz"))
    fx, fz, p = s.casadi_eval(om, ph, vx, vz)
    x = ca.vertcat(om, ph, vx, vz)
    y = ca.vertcat(fx, fz, p)
    f = ca.Function("cp4", [x], [y])
    fj = ca.Function("cp4_jac", [x], [y, ca.jacobian(y, x)])
    rng = np.random.default_rng(seed)
    R = s.R
    xs = [np.concatenate([rng.uniform(-36.6, 36.6, n_cp), rng.uniform(0, 2 * np.pi, n_cp),
                          rng.uniform(-1, 1, n_cp), rng.uniform(-1, 1, n_cp)])
          for _ in range(16)]

    def timeit(fun):
        ts = []
        for k in range(repeats):
            xk = xs[k % len(xs)]
            t0 = time.perf_counter()
            fun(xk)
            ts.append(time.perf_counter() - t0)
        return float(np.median(ts)) * 1e6

    t_eval = timeit(f)
    t_jac = timeit(fj)
    return {
        "n_cp": n_cp,
        "eval_us": t_eval,
        "eval_jac_us": t_jac,
        "sx_instructions_eval": int(f.n_instructions()),
        "sx_instructions_eval_jac": int(fj.n_instructions()),
        "terms": int(sum(len(s.terms[c]) for c in COMPONENTS)),
        "K": s.K,
        "R": R,
        "note": "median wall time per call of the CasADi SX virtual machine (Python call overhead included)",
    }
