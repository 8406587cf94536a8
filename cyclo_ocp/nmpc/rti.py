"""The real-time iteration and the EKF as CasADi Functions: what the C library is made of.

:class:`~cyclo_ocp.nmpc.controller.NMPC` runs its step in numpy; this module writes the
same step as symbolic CasADi Functions (MX graphs calling the model's SX functions), which
CasADi's code generator turns into C (:mod:`cyclo_ocp.nmpc.export`) and which can also be
evaluated from Python for checks. Everything fixed by the settings (weights, blocking,
constraint rows) is a constant of the graph; everything that changes between samples or at
a fault is an input.

``rti_function(nmpc)``, one Gauss-Newton step up to its QP (preparation and the feedback's
QP data, ``NMPC.prepare`` and ``NMPC._solve_qp`` before the solve)::

    (x_hat[12], X[12 x N+1], U[nu x N], u_prev[nu], P[np x N], Xref[12 x N], Uref[nu x N],
     lo[nu], hi[nu], omega_max[n_cp], health[n_cp])
        -> (M[(12 + 1) N x nV], Hc[nz x nz], v[(12 + 1) N], g_rest[nz] (the Hessian is Hc + M'M
            and the gradient M'v + g_rest on the moves: :func:`qp_data`), Ast[nz x n_soft] (the
            soft tilt rows transposed: row-major; the fixed rows are constants),
            lb[nz + nc], ub[nz + nc] (bounds, then rows), Gam dx0[12 x N], c[12 x N],
            G[12 N x nV], cost)

The QP itself is solved by DAQP through ``cmpc_qp_solve`` (``data/cmpc/cmpc_qp.c``: the same
call the Python backend makes, warm-startable, which CasADi's conic is not), and the plan is
updated from its solution by :func:`plan_update` (in C: ``cmpc_rti``).

The matrices are column-major stage by stage: the memory of numpy's (N + 1, 12) plan.
``shift_function``: the plan moved one sample on. ``ekf_predict_function`` /
``ekf_update_function``: :class:`~cyclo_ocp.nmpc.estimator.CurrentEKF`'s two halves, the
process Jacobian chained through the structured model Jacobian (``PredictionModel.fjv_builder``)
instead of AD of the expanded RK4 step (700k SX instructions), equal within round-off.
"""

from __future__ import annotations

import math
from dataclasses import replace

import casadi as ca
import numpy as np

from ..names import NX
from .prediction import _stage_lin

SOFT_SIGN = (1.0, -1.0, 1.0, -1.0)   # +/- roll, +/- pitch (NMPC.prepare's soft tilt rows)
SOFT_STATE = (3, 3, 4, 4)
SOFT_SLACK = (0, 0, 1, 1)


def _sx_model(pm):
    """The prediction model with its SX functions (not the compiled ones) for code generation."""
    return replace(pm, fj=pm.fj_sx, f_fast=pm.f)


def _block_place(Bk, b: int, nu: int, nV: int):
    """``Bk`` (12 x nu) in the columns of control block ``b`` of a 12 x nV matrix (sparse zeros)."""
    parts = [ca.MX(NX, b * nu), Bk, ca.MX(NX, nV - (b + 1) * nu)]
    return ca.horzcat(*[q for q in parts if q.size2() > 0])


def _constants(nmpc):
    """The fixed matrices of the condensed QP (the same formulas as ``NMPC.prepare``)."""
    s, N, nu = nmpc.s, nmpc.N, nmpc.nu
    su = math.sqrt(s.w_control * s.sample_time_s) / nmpc.scale
    Su = np.tile(su, N)
    sr = math.sqrt(s.w_rate * s.sample_time_s) / (nmpc.scale * s.sample_time_s)
    Sr = np.tile(sr, N)
    SrD = Sr[:, None] * nmpc.DT
    su2 = np.add.reduceat((Su ** 2).reshape(N, nu), nmpc.starts, axis=0).ravel()
    W = np.array([nmpc._state_weights(k) for k in range(1, N + 1)])      # (N, 12)
    nb = len(nmpc.starts)
    Sblk = np.zeros((N, nb))                                             # sum of the stages of each block
    Sblk[np.arange(N), nmpc.block_of] = 1.0
    return dict(Su=Su, Sr=Sr, H_const=np.diag(su2) + SrD.T @ SrD, SrD_T=SrD.T.copy(), W=W, Sblk=Sblk)


def rti_function(nmpc, name: str = "cmpc_rti") -> ca.Function:
    """One RTI step of ``nmpc`` (its settings, blocking and rows at the time of the call)."""
    m, s = nmpc.m, nmpc.s
    N, nu, npar, ncp = nmpc.N, nmpc.nu, m.np_, m.n_cp
    nb = len(nmpc.starts)
    nV = nb * nu
    bo = [int(b) for b in nmpc.block_of]
    C = _constants(nmpc)
    x_hat = ca.MX.sym("x_hat", NX)
    X = ca.MX.sym("X", NX, N + 1)
    U = ca.MX.sym("U", nu, N)
    u_prev = ca.MX.sym("u_prev", nu)
    P = ca.MX.sym("P", npar, N)
    Xref = ca.MX.sym("Xref", NX, N)
    Uref = ca.MX.sym("Uref", nu, N)
    lo, hi = ca.MX.sym("lo", nu), ca.MX.sym("hi", nu)
    wmax = ca.MX.sym("omega_max", ncp)
    health = ca.MX.sym("health", ncp)
    ins = [x_hat, X, U, u_prev, P, Xref, Uref, lo, hi, wmax, health]
    # ---- preparation: stage sensitivities at the guess
    Pm = ca.vertcat(P[0:6, :], P[6:, :] * ca.repmat(health, 1, N)) if ncp else P
    lin = _stage_lin(_sx_model(m)).map(N)
    Xn, Aall, Ball, pw, dPx, dPu = lin(X[:, :N], U, Pm)
    A = [Aall[:, k * NX:(k + 1) * NX] for k in range(N)]
    B = [Ball[:, k * nu:(k + 1) * nu] for k in range(N)]
    gaps = Xn - X[:, 1:]
    # condensed prediction dX_{k+1} = Gam_k dx0 + G_k dV + c_k (block-lower-triangular G)
    G, Gam, c = [_block_place(B[0], bo[0], nu, nV)], [A[0]], [gaps[:, 0]]
    for k in range(1, N):
        G.append(A[k] @ G[-1] + _block_place(B[k], bo[k], nu, nV))
        Gam.append(A[k] @ Gam[-1])
        c.append(A[k] @ c[-1] + gaps[:, k])
    e = X[:, 1:] - Xref
    dpsi = e[5, :]
    e = ca.vertcat(e[0:5, :], 2.0 * ca.sin(0.5 * dpsi), e[6:, :])
    jd = ca.vertcat(ca.DM.ones(5, N), ca.cos(0.5 * dpsi), ca.DM.ones(6, N))
    Wt = ca.DM(C["W"].T)
    rx, jx = Wt * e, Wt * jd
    # row scaling as an elementwise product (a diagonal matrix product is a generic sparse one in C)
    Mx = ca.vertcat(*[G[k] * ca.repmat(jx[:, k], 1, nV) for k in range(N)])
    Mx0 = ca.vertcat(*[Gam[k] * ca.repmat(jx[:, k], 1, NX) for k in range(N)])
    r0x = ca.vertcat(*[rx[:, k] + jx[:, k] * c[k] for k in range(N)])
    sp = math.sqrt(s.w_power * s.sample_time_s) / 100.0
    dPxk = [dPx[:, k * NX:(k + 1) * NX] for k in range(N)]
    dPuk = [dPu[:, k * nu:(k + 1) * nu] for k in range(N)]
    Mp, Mp0, r0p = [], [], []
    for k in range(N):
        row = sp * _place_row(dPuk[k], bo[k], nu, nV)
        if k == 0:
            Mp.append(row)
            Mp0.append(sp * dPxk[0])
            r0p.append(sp * pw[0])
        else:
            Mp.append(sp * dPxk[k] @ G[k - 1] + row)
            Mp0.append(sp * dPxk[k] @ Gam[k - 1])
            r0p.append(sp * pw[k] + sp * dPxk[k] @ c[k - 1])
    M = ca.vertcat(Mx, *Mp)
    Md0 = ca.vertcat(Mx0, *Mp0)
    r0 = ca.vertcat(r0x, *r0p)
    Ubar = ca.vec(U)
    ru = ca.DM(C["Su"]) * (Ubar - ca.vec(Uref))
    dU_rows = ca.horzcat(U[:, 0] - u_prev, U[:, 1:] - U[:, :-1]) if N > 1 else U[:, 0] - u_prev
    rr = ca.DM(C["Sr"]) * ca.vec(dU_rows)
    g_u = ca.vec(ca.reshape(ca.DM(C["Su"]) * ru, nu, N) @ ca.DM(C["Sblk"]))
    # the Hessian is Hc + M'M and the gradient M'v + g_rest: the products with M (the step's
    # largest, 260 x 77 for station keeping) are left to cmpc.c's dense loops (CasADi's
    # generated sparse products and transposes took a third of the step)
    Hc = ca.diagcat(ca.DM(C["H_const"]), s.w_slack * ca.DM.eye(nmpc.n_slack))
    # ---- feedback: the new estimate enters the gradient and the soft rows
    dx0 = x_hat - X[:, 0]
    dx0 = ca.vertcat(dx0[0:5], ca.remainder(dx0[5], 2 * math.pi), dx0[6:])
    v = r0 + Md0 @ dx0
    g_rest = ca.vertcat(g_u + ca.DM(C["SrD_T"]) @ rr, ca.DM.ones(nmpc.n_slack) * s.w_slack_linear)
    lbx, ubx, lba, uba, As = _bounds_and_soft_rows(nmpc, U, X, u_prev, lo, hi, wmax, G, Gam, c, dx0, nV)
    cost = ca.sumsqr(r0) + ca.sumsqr(ru) + ca.sumsqr(rr)
    # the QP is solved outside (cmpc_qp.c, warm-startable); the plan update needs Gam dx0, c and G
    Gd = ca.horzcat(*[Gam[k] @ dx0 for k in range(N)])
    Cs = ca.horzcat(*c)
    Gs = ca.densify(ca.vertcat(*G))
    return ca.Function(name, ins, [ca.densify(M), ca.densify(ca.MX(Hc)), v, g_rest, ca.densify(As.T),
                                   ca.vertcat(lbx, lba), ca.vertcat(ubx, uba), Gd, Cs, Gs, cost],
                       ["x_hat", "X", "U", "u_prev", "P", "Xref", "Uref", "lo", "hi", "omega_max", "health"],
                       ["M", "Hc", "v", "g_rest", "Ast", "lb", "ub", "Gd", "c", "G", "cost"])


def qp_data(nmpc, M, Hc, v, g_rest, Ast):
    """The QP's Hessian, gradient and rows from :func:`rti_function`'s outputs (numpy; ``cmpc_rti``
    forms them in C): ``H = Hc + M'M`` and ``g = M'v + g_rest`` on the control moves, the rows
    the fixed octagon and rate rows (``nmpc.A_fixed_v``) above the soft tilt rows."""
    M = np.asarray(M)
    nV = M.shape[1]
    H = np.array(Hc, dtype=float)
    H[:nV, :nV] += M.T @ M
    g = np.array(g_rest, dtype=float).ravel()
    g[:nV] += M.T @ np.asarray(v).ravel()
    A = np.vstack([nmpc.A_fixed_v, np.asarray(Ast).T])
    return H, g, A


def plan_update(nmpc, X, U, x_hat, lo, hi, Gd, c, G, z):
    """The plan after the QP (numpy; ``cmpc_rti`` does the same in C): ``X_{k+1} + Gam_k dx0 +
    G_k dV + c_k`` and the controls moved by their block's step, clipped to the boxes.
    Matrices as :func:`rti_function` returns them (column-major, one stage per column)."""
    N, nu = nmpc.N, nmpc.nu
    nV = len(nmpc.starts) * nu
    dV = np.asarray(z)[:nV].reshape(-1, nu)
    Gz = (np.asarray(G) @ np.asarray(z)[:nV]).reshape(N, NX).T
    Xn = np.array(X, dtype=float)
    Xn[:, 0] = x_hat
    Xn[:, 1:] = Xn[:, 1:] + ((np.asarray(Gd) + Gz) + np.asarray(c))
    Un = np.clip(np.asarray(U) + dV[nmpc.block_of].T, np.asarray(lo)[:, None], np.asarray(hi)[:, None])
    return Xn, Un


def _place_row(row, b: int, nu: int, nV: int):
    parts = [ca.MX(1, b * nu), row, ca.MX(1, nV - (b + 1) * nu)]
    return ca.horzcat(*[q for q in parts if q.size2() > 0])


def _bounds_and_soft_rows(nmpc, U, X, u_prev, lo, hi, wmax, G, Gam, c, dx0, nV):
    """The QP's bounds and the kept rows (``NMPC._solve_qp``), in the order of ``row_keep``."""
    N, nu, s = nmpc.N, nmpc.nu, nmpc.s
    starts = [int(k) for k in nmpc.starts]
    ends = starts[1:] + [N]
    lb_blocks, ub_blocks = [], []
    for k0, k1 in zip(starts, ends):
        lb_b, ub_b = lo - U[:, k0], hi - U[:, k0]
        for k in range(k0 + 1, k1):
            lb_b, ub_b = ca.fmax(lb_b, lo - U[:, k]), ca.fmin(ub_b, hi - U[:, k])
        lb_blocks.append(lb_b)
        ub_blocks.append(ub_b)
    lbx = ca.vertcat(*lb_blocks, ca.DM.zeros(nmpc.n_slack))
    ubx = ca.vertcat(*ub_blocks, ca.DM.inf(nmpc.n_slack))
    lba, uba = [], []
    ob = math.sqrt(2.0) * wmax
    for k in starts:                       # octagon rows at block starts
        for ci, (ia, ib) in enumerate(nmpc.m.cp_slots):
            for sgn in (1.0, -1.0):
                row = U[ia, k] + sgn * U[ib, k]
                lo_r, up_r = -ob[ci] - row, ob[ci] - row
                lba.append(ca.fmin(lo_r, up_r))
                uba.append(up_r)
    rlim = ca.DM(nmpc.rate * s.sample_time_s)
    for k in starts:                       # rate rows at block starts
        row = U[:, k] - (u_prev if k == 0 else U[:, k - 1])
        lo_r, up_r = -rlim - row, rlim - row
        lba.append(ca.fmin(lo_r, up_r))
        uba.append(up_r)
    soft = np.asarray(nmpc.soft_keep).reshape(N, 4)
    As_rows = []
    for k in range(N):
        for r in range(4):
            if not soft[k, r]:
                continue
            sg, j = SOFT_SIGN[r], SOFT_STATE[r]
            slack = ca.DM.zeros(1, nmpc.n_slack)
            slack[SOFT_SLACK[r]] = -1.0
            As_rows.append(ca.horzcat(sg * G[k][j, :], slack))
            bs = s.soft_roll_pitch_rad - sg * (X[j, k + 1] + c[k][j])
            lba.append(-ca.inf)
            uba.append(bs - sg * Gam[k][j, :] @ dx0)
    return lbx, ubx, ca.vertcat(*lba), ca.vertcat(*uba), ca.vertcat(*As_rows)


def shift_function(nmpc, name: str = "cmpc_shift") -> ca.Function:
    """``(X, U, p_last) -> (X, U)``: ``NMPC.shift`` (the last state propagated by one RK4 step with
    the last control)."""
    from .prediction import _integrate

    pm, N = nmpc.m, nmpc.N
    X = ca.MX.sym("X", NX, N + 1)
    U = ca.MX.sym("U", nmpc.nu, N)
    p = ca.MX.sym("p_last", pm.np_)
    n = max(1, int(pm.settings.substeps))
    x_last = _integrate(pm.f, X[:, N], U[:, N - 1], p, pm.dt / n, n, pm.settings.integrator == "euler")
    return ca.Function(name, [X, U, p], [ca.horzcat(X[:, 1:], x_last), ca.horzcat(U[:, 1:], U[:, N - 1])],
                       ["X", "U", "p_last"], ["X_next", "U_next"])


def ekf_predict_function(ekf, name: str = "cmpc_ekf_predict") -> ca.Function:
    """``(z[15], Pc[15 x 15], u[nu], p[np]) -> (z, Pc)``: ``CurrentEKF.predict`` with the stage
    parameters ``p`` already assembled (fluid velocity = estimated current + previewed wave)."""
    pm = ekf.m
    fjv = pm.fjv_builder()
    z = ca.MX.sym("z", NX + 3)
    Pc = ca.MX.sym("Pc", NX + 3, NX + 3)
    u = ca.MX.sym("u", pm.nu)
    p = ca.MX.sym("p", pm.np_)
    n = max(1, int(pm.settings.substeps))
    h = pm.dt / n
    x = z[:NX]
    S = ca.horzcat(ca.MX.eye(NX), ca.MX(NX, 3))        # d x_k / d(x, v)
    E = ca.horzcat(ca.MX(3, NX), ca.MX.eye(3))          # d v / d(x, v)
    xk = x
    for _ in range(n):
        k1, A1, V1 = fjv(xk, u, p)
        d1 = A1 @ S + V1 @ E
        k2, A2, V2 = fjv(xk + h / 2 * k1, u, p)
        d2 = A2 @ (S + h / 2 * d1) + V2 @ E
        k3, A3, V3 = fjv(xk + h / 2 * k2, u, p)
        d3 = A3 @ (S + h / 2 * d2) + V3 @ E
        k4, A4, V4 = fjv(xk + h * k3, u, p)
        d4 = A4 @ (S + h * d3) + V4 @ E
        xk = xk + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        S = S + h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
    Bv = S[:, NX:] if ekf.s.enabled else ca.MX(NX, 3)
    F = ca.vertcat(ca.horzcat(S[:, :NX], Bv), ca.horzcat(ca.MX(3, NX), ca.MX.eye(3)))
    Pn = F @ Pc @ F.T + ca.DM(ekf.Q)
    if not ekf.s.enabled:
        Pn = ca.diagcat(Pn[:NX, :NX], ca.MX(3, 3))
    return ca.Function(name, [z, Pc, u, p], [ca.vertcat(xk, z[NX:]), Pn], ["z", "Pc", "u", "p"], ["z_next", "Pc_next"])


def ekf_update_function(ekf, name: str = "cmpc_ekf_update") -> ca.Function:
    """``(z, Pc, y[12]) -> (z, Pc)``: ``CurrentEKF.update`` (Joseph form)."""
    z = ca.MX.sym("z", NX + 3)
    Pc = ca.MX.sym("Pc", NX + 3, NX + 3)
    y = ca.MX.sym("y", NX)
    innov = y - z[:NX]
    innov = ca.vertcat(innov[0:3], ca.remainder(innov[3], 2 * math.pi), innov[4],
                       ca.remainder(innov[5], 2 * math.pi), innov[6:])
    R = ca.DM(ekf.R)
    S = Pc[:NX, :NX] + R
    K = ca.solve(S, Pc[:NX, :]).T
    zn = z + K @ innov
    I_KH = ca.DM.eye(NX + 3) - ca.horzcat(K, ca.MX(NX + 3, 3))
    Pn = I_KH @ Pc @ I_KH.T + K @ R @ K.T
    return ca.Function(name, [z, Pc, y], [zn, 0.5 * (Pn + Pn.T)], ["z", "Pc", "y"], ["z_next", "Pc_next"])
