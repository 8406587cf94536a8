"""Written-out first and second derivatives of the energy form's loss (CasADi SX).

The energy form (:mod:`cyclo_ocp.propeller.surrogate`) writes the shaft power as
P = -(Re G wp + Im G wq) + L with

    L = D0(W) exp(n_u h(n)) + sigma^3 n_u^2 q(n, sigma)^2,   D0 = Re G(0, W) wp + Im G(0, W) wq.

CasADi's automatic Hessian of L costs about eighteen times L itself (21 000 SX instructions
for the 207-term loss of the first energy fit), more than the whole force Hessian. Here L is
carried as a *jet*: (value, gradient, Hessian) in x = y / vscale, y = (u, wp, wq). The
polynomial parts (h, q and the stopped rotor's force) get their jets from ten dot products
over shared monomials per radial power (value, three first and six second derivatives in n),
chained to x through sigma and n = x / sigma; the rest is the product and exp rules on 3x3
matrices. Values agree with :meth:`CPSurrogate.loss` to rounding.
"""

from __future__ import annotations

from typing import Any, Sequence

__all__ = ["poly_jet", "loss_jet", "stopped_drag_terms"]

_PAIRS = ((0, 0), (1, 0), (2, 0), (1, 1), (2, 1), (2, 2))


def _powers(x, kmax: int) -> list:
    """[1, x, x^2, ..., x^kmax] by repeated multiplication (numpy or CasADi)."""
    out = [1.0]
    for _ in range(kmax):
        out.append(x if len(out) == 1 else out[-1] * x)
    return out


def _radial_powers(sigma, inv):
    """k -> sigma^k (any integer k), each power built once from its neighbour and cached."""
    cache: dict = {0: 1.0, 1: sigma, -1: inv}

    def r(k: int):
        if k not in cache:
            cache[k] = r(k - 1) * sigma if k > 0 else r(k + 1) * inv
        return cache[k]

    return r


def _accumulate(terms, coef, mono, order: int) -> dict:
    """Per radial power j: the polynomial in n, its 3 first and (order 2) 6 second derivatives."""
    n_acc = 10 if order == 2 else 4
    groups: dict = {}
    for ck, (a, b, c, j) in zip(coef, terms):
        ck = float(ck)
        if ck == 0.0:
            continue
        e = (a, b, c)
        acc = groups.setdefault(j, [0.0] * n_acc)
        acc[0] = acc[0] + ck * mono(e)
        for i in range(3):
            if e[i]:
                d = list(e)
                d[i] -= 1
                acc[1 + i] = acc[1 + i] + ck * e[i] * mono(tuple(d))
        if order == 2:
            for k, (i, l) in enumerate(_PAIRS):
                d = list(e)
                coef_il = d[i]
                d[i] -= 1
                coef_il *= d[l]
                d[l] -= 1
                if coef_il:
                    acc[4 + k] = acc[4 + k] + ck * coef_il * mono(tuple(d))
    return groups


def poly_jet(x: Sequence[Any], e2: float, parts, order: int = 2):
    """Jet of sum_k w_k sum_t c_t sigma^(m_k + j_t) n^alpha_t in x (3 coordinates).

    Parameters
    ----------
    x : three SX scalars (or 0.0 for a coordinate held at zero), dimensionless.
    e2 : float
        (eps / vscale)^2, the regularisation inside sigma = sqrt(|x|^2 + e2).
    parts : list of (terms, coef, m, w)
        Exponents [a, b, c, j], coefficients, base radial power m and weight w (float or SX).
    order : 1 or 2
        2 also returns the Hessian.

    Returns
    -------
    (value, gradient 3x1, Hessian 3x3 or None), derivatives with respect to x.
    """
    import casadi as ca
    sigma = ca.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + e2)
    inv = 1.0 / sigma
    n = [xi * inv for xi in x]
    allt = [t for terms, *_ in parts for t in terms]
    pw = [_powers(n[i], max((t[i] for t in allt), default=0)) for i in range(3)]
    cache: dict = {}

    def mono(e):
        if e not in cache:
            v = 1.0
            for i in range(3):
                if e[i]:
                    v = pw[i][e[i]] if isinstance(v, float) else v * pw[i][e[i]]
            cache[e] = v
        return cache[e]

    radial = _radial_powers(sigma, inv)
    val = F_s = F_ss = 0.0
    F_n, F_sn, F_nn = [0.0] * 3, [0.0] * 3, [0.0] * 6
    for terms, coef, m0, w in parts:
        for j, acc in sorted(_accumulate(terms, coef, mono, order).items()):
            m = m0 + j
            w0 = w * radial(m)
            val = val + w0 * acc[0]
            for i in range(3):
                F_n[i] = F_n[i] + w0 * acc[1 + i]
            if m:  # d/dsigma of sigma^m (none for m = 0)
                w1 = w * m * radial(m - 1)
                F_s = F_s + w1 * acc[0]
                if order == 2:
                    if m != 1:
                        F_ss = F_ss + w * m * (m - 1) * radial(m - 2) * acc[0]
                    for i in range(3):
                        F_sn[i] = F_sn[i] + w1 * acc[1 + i]
            if order == 2:
                for k in range(6):
                    F_nn[k] = F_nn[k] + w0 * acc[4 + k]
    nv = ca.vertcat(*[ca.SX(ni) if isinstance(ni, float) else ni for ni in n])
    a = ca.vertcat(*[ca.SX(v) if isinstance(v, float) else v for v in F_n])
    an = ca.dot(a, nv)
    grad = F_s * nv + (a - an * nv) * inv  # d sigma = n, dn = (I - n n') / sigma
    if order == 1:
        return val, grad, None
    b = ca.vertcat(*[ca.SX(v) if isinstance(v, float) else v for v in F_sn])
    Hnn = ca.vertcat(ca.horzcat(F_nn[0], F_nn[1], F_nn[2]), ca.horzcat(F_nn[1], F_nn[3], F_nn[4]),
                     ca.horzcat(F_nn[2], F_nn[4], F_nn[5]))
    nn = nv @ nv.T
    P = ca.SX.eye(3) - nn
    Dn = P * inv
    Db = Dn @ b
    H = (F_ss * nn + F_s * inv * P + Dn @ Hnn @ Dn + nv @ Db.T + Db @ nv.T
         - (a @ nv.T + nv @ a.T + an * (ca.SX.eye(3) - 3 * nn)) * inv * inv)
    return val, grad, H


def stopped_drag_terms(sur) -> tuple[list, list]:
    """D0 = Re G(0, W) wp + Im G(0, W) wq as one polynomial of base radial power 3 (times vscale).

    At u = 0 only the force terms with a = 0 survive; Re G wp + Im G wq = vscale sigma
    (Re G n_p + Im G n_q), so a Re G term n^(0, b, c) becomes n^(0, b + 1, c) and an Im G term
    n^(0, b, c + 1), one radial power up. Terms landing on the same exponents are merged
    (about half of them): fewer dot products in the jet.
    """
    merged: dict = {}
    for comp, shift in (("gr", (0, 1, 0)), ("gi", (0, 0, 1))):
        for (a, b, c, j), ck in zip(sur.terms[comp], sur.coef[comp]):
            if a == 0 and ck != 0.0:
                key = (0, b + shift[1], c + shift[2], j)
                merged[key] = merged.get(key, 0.0) + float(ck)
    keys = sorted(merged)
    return [list(k) for k in keys], [merged[k] for k in keys]


# ------------------------------------------------------------------ jet arithmetic
def _mul(p, q):
    H = None
    if p[2] is not None:
        H = p[0] * q[2] + q[0] * p[2] + p[1] @ q[1].T + q[1] @ p[1].T
    return p[0] * q[0], p[0] * q[1] + q[0] * p[1], H


def _add(p, q):
    return p[0] + q[0], p[1] + q[1], None if p[2] is None else p[2] + q[2]


def _exp(p):
    import casadi as ca
    e = ca.exp(p[0])
    return e, e * p[1], None if p[2] is None else e * (p[2] + p[1] @ p[1].T)


def _scale(p, c):
    return c * p[0], c * p[1], None if p[2] is None else c * p[2]


def _drop_u(p):
    """The jet of a function of (wp, wq) only: the u row and column set to zero."""
    import casadi as ca
    g = ca.vertcat(0, p[1][1], p[1][2])
    H = None
    if p[2] is not None:
        H = ca.SX(3, 3)
        H[1:, 1:] = p[2][1:, 1:]
    return p[0], g, H


def loss_jet(sur, y, order: int = 2):
    """(L, dL/dy, d2L/dy2 or None) of the energy form's loss at y = (u, wp, wq) [m/s].

    ``sur`` is an energy-form :class:`~cyclo_ocp.propeller.surrogate.CPSurrogate`; L in W,
    the gradient in W s/m, the Hessian in W s^2/m^2 (3x3 SX).
    """
    import casadi as ca
    vs = sur.vscale
    e2 = (sur.eps / vs) ** 2
    x = [y[0] / vs, y[1] / vs, y[2] / vs]
    sigma = ca.sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + e2)
    inv = 1.0 / sigma
    nv = ca.vertcat(x[0] * inv, x[1] * inv, x[2] * inv)
    nn = nv @ nv.T
    I3 = ca.SX.eye(3)
    eu, ep, eq = (ca.DM([[1.0], [0.0], [0.0]]), ca.DM([[0.0], [1.0], [0.0]]), ca.DM([[0.0], [0.0], [1.0]]))
    two = order == 2
    zero = ca.SX(3, 3) if two else None
    s_j = (sigma, nv, (I3 - nn) * inv if two else None)
    nu = nv[0]
    nu_j = (nu, (eu - nu * nv) * inv,
            -(eu @ nv.T + nv @ eu.T + nu * (I3 - 3 * nn)) * inv * inv if two else None)
    xu_j = (x[0], ca.SX(eu), zero)
    S_j = _mul(s_j, _mul(xu_j, xu_j))  # sigma^3 n_u^2 = sigma xu^2
    h_j = poly_jet(x, e2, [(sur.loss_terms["h"], sur.loss_coef["h"], 0, 1.0)], order)
    q_j = poly_jet(x, e2, [(sur.loss_terms["q"], sur.loss_coef["q"], 0, 1.0)], order)
    d0_j = _scale(_drop_u(poly_jet([0.0, x[1], x[2]], e2, [stopped_drag_terms(sur) + (3, 1.0)], order)), vs)
    L = _add(_mul(d0_j, _exp(_mul(nu_j, h_j))), _mul(S_j, _mul(q_j, q_j)))
    return L[0], L[1] / vs, None if L[2] is None else L[2] / (vs * vs)
