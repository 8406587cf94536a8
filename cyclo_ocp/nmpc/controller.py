"""Nonlinear MPC by multiple shooting: real-time iteration (default) or converged SQP.

Each sample solves one Gauss-Newton SQP step of

    min  sum_k |r_x(x_k)|^2 + |r_u(u_k)|^2 + |r_P(x_k, u_k)|^2 + |r_du(u_k - u_{k-1})|^2 + slack cost
    s.t. x_{k+1} = F(x_k, u_k, p_k) (RK4 step, multiple shooting),  x_0 = x_hat,
         control bounds, CP speed limit (an octagon in (a, b)), rate limits,
         |roll|, |pitch| <= limit + s (soft, slack s >= 0),

with quadratic residuals on position, depth, attitude (heading through 2 sin(dpsi / 2), no
wrap-around) and velocity errors, control effort, shaft power and control rates
(Diehl, Bock, Schloeder 2005: real-time iteration; Gros et al. 2020, "From linear to
nonlinear MPC", Sec. 5). The QP is condensed onto the control moves (the shooting gaps and
the initial-state deviation carried through the chained stage Jacobians, as ACADO does) and
solved by a dense active-set solver (DAQP by default; qpOASES or OSQP selectable).

Preparation (``prepare``): the stage Jacobians, the condensed Hessian and everything that
does not depend on the new state estimate. Feedback (``feedback``): the gradient and the
constraint bounds for x_hat, one QP solve, the control to apply.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..names import NX
from . import daqp_qp
from .prediction import PredictionModel

FAULT_BOX_RAD_S = 1e-3   # bound on the controls of a CP the controller knows is stuck
SPIN_UP_RAD_S = 10.0 * 2.0 * math.pi / 60.0   # 10 rpm: the plan's guess for a stopped CP (initialise)
LM_INITIAL = 0.1      # converged mode: Levenberg-Marquardt weight per (du / u_scale)^2 at a sample's start
LM_MIN = 1e-6


@dataclass(frozen=True)
class MPCSettings:
    """Horizon, weights, limits and solver of the NMPC (SI units)."""

    horizon: int = 20
    sample_time_s: float = 0.25
    mode: str = "rti"                         # "rti" (one SQP step per sample) or "converged"
    max_sqp_iter: int = 15                    # converged mode
    sqp_tol: float = 1e-4                     # converged mode: max gap; max |du| (scaled) or decrement (relative)
    line_search_min_step: float = 1.0 / 64    # converged mode: the shortest step tried on the merit function
    qp_solver: str = "daqp"                   # "daqp", "qpoases" or "osqp"
    qp_warm_start: bool = False               # daqp: start each QP from the last one's working set, shifted
    w_position: tuple = (20.0, 20.0, 40.0)    # per m^2 (north, east, down)
    w_attitude: tuple = (5.0, 5.0, 40.0)      # per rad^2 (roll, pitch, heading)
    w_velocity: tuple = (5.0, 5.0, 5.0, 1.0, 1.0, 5.0)  # per (m/s)^2, (rad/s)^2
    terminal_factor: float = 5.0
    w_control: float = 1e-3                   # per (u / u_max)^2
    w_power: float = 1e-3                     # per (P / 100 W)^2, shaft power
    w_rate: float = 0.5                       # per (du / (u_max dt))^2
    cp_rate_limit_rad_s2: float = 20.0        # |d(a, b)/dt| limit per component
    fin_rate_limit_rad_s: float = 0.35
    screw_rate_limit_rad_s2: float = 20.0
    soft_roll_pitch_rad: float = 0.17         # soft limit on |roll| and |pitch|
    w_slack: float = 1e3
    w_slack_linear: float = 1e2
    cp_fault: tuple = ()                      # indices of CPs the controller knows are stuck
    preview: bool = False                     # wave preview: predicted wave kinematics over the horizon
    blocks: tuple = ()                        # move blocking: stages per control block (sum = horizon); () none
    position_frame: str = "ned"               # "ned"; "reference": north/east weights on the reference heading's x/y


@dataclass
class StepInfo:
    """What one controller call did."""

    ok: bool
    qp_status: str = ""
    iterations: int = 0
    prep_s: float = 0.0
    feedback_s: float = 0.0
    qp_s: float = 0.0
    lin_s: float = 0.0
    cost: float = float("nan")
    converged: bool = True                    # converged mode: the SQP met sqp_tol (RTI: always True)
    step_length: float = 1.0                  # converged mode: the last line-search step accepted


class NMPC:
    """Multiple-shooting NMPC on a :class:`PredictionModel`."""

    def __init__(self, model: PredictionModel, settings: MPCSettings):
        self.m, self.s = model, settings
        N, nu = settings.horizon, model.nu
        self.N, self.nu = N, nu
        self.lin = model.stage_linearisation(N)
        veh = model.vehicle
        # control scales and bounds in the Cartesian controls
        scale, lo, hi, rate = np.ones(nu), np.zeros(nu), np.zeros(nu), np.zeros(nu)
        for i, j in model.other_slots:
            ch = veh.channels[j]
            lo[i], hi[i] = ch.lower, ch.upper
            scale[i] = max(abs(ch.lower), abs(ch.upper))
            rate[i] = settings.screw_rate_limit_rad_s2 if ch.name == "screw" else settings.fin_rate_limit_rad_s
        self.omega_max = []
        for k, cp in enumerate(veh.cps):
            ch = veh.channels[veh.channel_index(f"{cp.name}_speed")]
            wmax = min(abs(ch.lower), abs(ch.upper))
            r = wmax * math.cos(math.pi / 8)      # octagon inscribed in the speed circle
            if k in settings.cp_fault:
                r = FAULT_BOX_RAD_S
            self.omega_max.append(r)
            for i in model.cp_slots[k]:
                lo[i], hi[i], scale[i] = -r, r, wmax
                rate[i] = settings.cp_rate_limit_rad_s2
        self.scale, self.lo, self.hi, self.rate = scale, lo, hi, rate
        self.n_slack = 2
        self.nz = N * nu + self.n_slack
        # rows: octagon (2 per CP per stage), rates (nu per stage), soft roll/pitch (4 per stage)
        self.n_oct = 2 * model.n_cp * N
        self.n_rate = nu * N
        self.n_soft = 4 * N
        self.nc = self.n_oct + self.n_rate + self.n_soft
        self._blocking()
        self.qp = self._make_qp()
        self.dqp = self._make_direct_qp()
        self._lin_buffers()
        self.X = None          # (N+1, 12) state trajectory guess
        self.U = None          # (N, nu) control trajectory guess
        self.u_prev = np.zeros(nu)
        self._prep = None
        self.health = np.ones(model.n_cp)
        for k in settings.cp_fault:
            self.health[k] = 0.0
        self._const_rows()

    # ------------------------------------------------------------------ set-up
    def _blocking(self):
        """Move blocking: U = T V with one control vector V_b held over each block of stages.

        The QP is solved in V (``nzv`` unknowns); the octagon and rate rows are kept at the
        first stage of each block only (the others repeat them), the box bounds of a block
        are the tightest over its stages. Without blocks T is the identity."""
        N, nu = self.N, self.nu
        blocks = tuple(int(b) for b in self.s.blocks) or (1,) * N
        if sum(blocks) != N or min(blocks) < 1:
            raise ValueError(f"control blocks {blocks} must be positive and sum to the horizon {N}")
        self.block_of = np.repeat(np.arange(len(blocks)), blocks)
        self.starts = np.concatenate([[0], np.cumsum(blocks)[:-1]]).astype(int)
        self.blocked = len(blocks) < N
        nb = len(blocks)
        T = np.zeros((N * nu, nb * nu))
        for k in range(N):
            T[k * nu:(k + 1) * nu, self.block_of[k] * nu:(self.block_of[k] + 1) * nu] = np.eye(nu)
        self.Tf = np.zeros((self.nz, nb * nu + self.n_slack))
        self.Tf[:N * nu, :nb * nu] = T
        self.Tf[N * nu:, nb * nu:] = np.eye(self.n_slack)
        start = np.zeros(N, bool)
        start[self.starts] = True
        oct_keep = np.repeat(start, 2 * self.m.n_cp)
        rate_keep = np.repeat(start, nu)
        # the soft tilt rows at the end of the first interval of each block and of the horizon
        soft_at = start.copy()
        soft_at[-1] = True
        if not self.blocked:
            soft_at[:] = True
        self.soft_keep = np.repeat(soft_at, 4)
        self.row_keep = np.concatenate([oct_keep, rate_keep, self.soft_keep])
        self.nzv = nb * nu + self.n_slack
        self.ncv = int(self.row_keep.sum())
        self._warm_start_shift(blocks, soft_at)

    def _warm_start_shift(self, blocks, soft_at):
        """Where each QP bound and row of the next sample takes its warm-start state from: the
        block (or soft-row stage) holding the stage one sample later (the plan's shift), the
        last ones their own."""
        N, nu, ncp = self.N, self.nu, self.m.n_cp
        nb = len(blocks)
        src = np.array([self.block_of[min(int(k0) + 1, N - 1)] for k0 in self.starts])
        self._var_perm = np.concatenate([(src[:, None] * nu + np.arange(nu)).ravel(),
                                         nb * nu + np.arange(self.n_slack)])
        oct_perm = (src[:, None] * 2 * ncp + np.arange(2 * ncp)).ravel()
        rate_perm = nb * 2 * ncp + (src[:, None] * nu + np.arange(nu)).ravel()
        stages = np.flatnonzero(soft_at)
        later = np.searchsorted(stages, stages + 1)          # the first kept stage >= k + 1
        soft_src = np.where(later < len(stages), later, np.arange(len(stages)))
        soft_perm = nb * (2 * ncp + nu) + (soft_src[:, None] * 4 + np.arange(4)).ravel()
        self._row_perm = np.concatenate([oct_perm, rate_perm, soft_perm]).astype(int)

    def _make_qp(self):
        sp_h = ca.Sparsity.dense(self.nzv, self.nzv)
        sp_a = ca.Sparsity.dense(self.ncv, self.nzv)
        solver = self.s.qp_solver
        opts = {"error_on_fail": False}
        if solver == "qpoases":
            opts.update({"printLevel": "none", "sparse": False})
        elif solver == "osqp":
            opts.update({"osqp": {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 4000}})
        elif solver == "daqp":
            pass
        return ca.conic("mpc_qp", solver, {"h": sp_h, "a": sp_a}, opts)

    def _make_direct_qp(self):
        """DAQP on numpy's memory (:mod:`.daqp_qp`: the same solver as ``conic('daqp')``, the same
        iterates when cold, without the DM conversions), or ``None`` (other solvers, no compiler)."""
        if self.s.qp_solver != "daqp":
            return None
        fn = daqp_qp.load()
        return None if fn is None else daqp_qp.DenseQP(self.nzv, self.ncv, fn, self.s.qp_warm_start)

    def _lin_buffers(self):
        """Zero-copy evaluation of the stage linearisation (``Function.buffer``): its inputs
        and outputs are numpy arrays owned here (CasADi's column-major matrices with one stage
        per column are numpy's C-ordered (stage, ...) arrays), so no DM is built per call."""
        N, nu, npar = self.N, self.nu, self.m.np_
        self._lin_in = [np.zeros((N, NX)), np.zeros((N, nu)), np.zeros((N, npar))]
        self._lin_out = [np.zeros((N, NX)), np.zeros((N, NX, NX)), np.zeros((N, nu, NX)),
                         np.zeros(N), np.zeros((N, NX)), np.zeros((N, nu))]
        f = self.lin
        if not all(f.sparsity_out(i).is_dense() for i in range(f.n_out())):
            # a buffer holds the nonzeros only: the structural zeros of A and dP/dx made explicit
            ins = [ca.MX.sym(f.name_in(i), f.sparsity_in(i)) for i in range(f.n_in())]
            f = ca.Function("mpc_stage_lin_dense", ins, [ca.densify(o) for o in f(*ins)])
        self._lin_dense = f
        try:
            buf, self._lin_eval = f.buffer()
        except (AttributeError, RuntimeError):      # an older CasADi: the ordinary call
            self._lin_eval = None
            return
        for i, a in enumerate(self._lin_in):
            buf.set_arg(i, memoryview(a))
        for i, a in enumerate(self._lin_out):
            buf.set_res(i, memoryview(a))
        self._lin_buf = buf                       # keeps the views alive

    def _linearise(self, X, U, Pm):
        """(Xn (N, 12), A (N, 12, 12), B (N, 12, nu), power (N,), dP/dx (N, 12), dP/du (N, nu))."""
        N, nu = self.N, self.nu
        if self._lin_eval is None:
            out = self.lin(X.T, U.T, Pm.T)
            return (np.array(out[0]).T, np.array(out[1]).reshape(NX, N, NX).transpose(1, 0, 2),
                    np.array(out[2]).reshape(NX, N, nu).transpose(1, 0, 2), np.array(out[3]).ravel(),
                    np.array(out[4]).reshape(N, NX), np.array(out[5]).reshape(N, nu))
        self._lin_in[0][:], self._lin_in[1][:], self._lin_in[2][:] = X, U, Pm
        self._lin_eval()
        o = self._lin_out
        return (o[0].copy(), o[1].transpose(0, 2, 1).copy(), o[2].transpose(0, 2, 1).copy(), o[3].copy(),
                o[4].copy(), o[5].copy())

    def _const_rows(self):
        """The rows of the octagon and rate constraints (fixed) and their bound offsets."""
        N, nu, m = self.N, self.nu, self.m
        A = np.zeros((self.n_oct + self.n_rate, self.nz))
        r = 0
        self.oct_bound = []
        for k in range(N):
            for c, (ia, ib) in enumerate(m.cp_slots):
                for sgn in (1.0, -1.0):
                    A[r, k * nu + ia] = 1.0
                    A[r, k * nu + ib] = sgn
                    self.oct_bound.append(math.sqrt(2) * self.omega_max[c])
                    r += 1
        for k in range(N):
            for i in range(nu):
                A[r, k * nu + i] = 1.0
                if k > 0:
                    A[r, (k - 1) * nu + i] = -1.0
                r += 1
        self.A_fixed = A
        self.oct_bound = np.array(self.oct_bound)
        self.A_fixed_v = A[self.row_keep[:A.shape[0]]] @ self.Tf
        # rate residual operator: D u - e0 u_prev
        D = np.eye(N * nu)
        for k in range(1, N):
            D[k * nu:(k + 1) * nu, (k - 1) * nu:k * nu] = -np.eye(nu)
        self.D = D
        self.DT = D @ self.Tf[:N * nu, :len(self.starts) * nu]
        self._H_const = None      # the effort and rate Hessians, built at the next preparation

    def initialise(self, x_hat: np.ndarray, u_guess: np.ndarray | None = None):
        """Start the plan at rest: states held at ``x_hat``, controls ``u_guess`` (Cartesian)."""
        u0 = np.zeros(self.nu) if u_guess is None else np.asarray(u_guess, float)
        self.X = np.tile(np.asarray(x_hat, float), (self.N + 1, 1))
        self.U = np.tile(u0, (self.N, 1))
        # A stopped rotor is a stationary point of the CP map in (a, b) (the force grows like
        # |a + ib|^2), so a Gauss-Newton step linearised there gets no CP authority and the
        # plan can stay stopped.  The plan's guess (not the applied control) is spun up.
        for ia, ib in self.m.cp_slots:
            stopped = np.hypot(self.U[:, ia], self.U[:, ib]) < SPIN_UP_RAD_S
            self.U[stopped, ia] = SPIN_UP_RAD_S
            self.U[stopped, ib] = 0.0
        self.u_prev = u0.copy()
        self._prep = None
        if self.dqp is not None:
            self.dqp.reset()

    # ------------------------------------------------------------------ residual pieces
    def _state_weights(self, k: int) -> np.ndarray:
        s = self.s
        w = np.concatenate([s.w_position, s.w_attitude, s.w_velocity]).astype(float)
        return np.sqrt(w * (s.terminal_factor if k == self.N else 1.0) * self.s.sample_time_s)

    def _state_residual(self, X, Xref):
        """r (N, 12) and the diagonal of dr/dx (N, 12) of the state errors at stages 1..N."""
        e = X - Xref
        if self.s.position_frame == "reference":
            e[:, 0:2] = np.einsum("kij,kj->ki", self._frame_rotation(Xref), e[:, 0:2])
        dpsi = e[:, 5].copy()     # not a view: e[:, 5] is overwritten below
        e[:, 5] = 2.0 * np.sin(0.5 * dpsi)
        jd = np.ones_like(e)
        jd[:, 5] = np.cos(0.5 * dpsi)
        if getattr(self, "_W", None) is None:
            self._W = np.array([self._state_weights(k) for k in range(1, self.N + 1)])
        W = self._W
        return W * e, W * jd

    @staticmethod
    def _frame_rotation(Xref) -> np.ndarray:
        """R(psi_ref)^T per stage (N, 2, 2): NED north/east errors to the reference heading's x/y.

        With a free heading the vehicle does not point north, and the heavy east weight
        (the sway axis at heading 000) must follow its sway axis."""
        c, s = np.cos(Xref[:, 5]), np.sin(Xref[:, 5])
        return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], 1)

    def _in_cost_frame(self, Xref, *arrays):
        """The condensed prediction arrays (stage, state, ...) with their north/east rows in
        the cost's frame (unchanged for ``position_frame`` ned)."""
        if self.s.position_frame != "reference":
            return arrays
        Rt = self._frame_rotation(Xref)
        out = []
        for a in arrays:
            b = a.copy()
            b[:, 0:2] = np.einsum("kij,kj...->ki...", Rt, a[:, 0:2])
            out.append(b)
        return out

    # ------------------------------------------------------------------ preparation
    def prepare(self, P: np.ndarray, Xref: np.ndarray, Uref: np.ndarray | None = None) -> float:
        """Linearise at the current guess and condense. ``P`` (N, np) stage parameters,
        ``Xref`` (N, 12) reference states at stages 1..N, ``Uref`` (N, nu) feed-forward."""
        t0 = time.perf_counter()
        N, nu = self.N, self.nu
        Pm = P.copy()
        Pm[:, 6:] = Pm[:, 6:] * self.health if self.m.n_cp else Pm[:, 6:]
        Xn, A, B, pw, dPx, dPu = self._linearise(self.X[:-1], self.U, Pm)
        t_lin = time.perf_counter() - t0
        gaps = Xn - self.X[1:]                            # d_k
        # condensed prediction in the block controls V (U = T V; T = I without blocking):
        # dX_{k+1} = Gam_k dx0 + G_k dV + c_k, G_k = A_k G_{k-1} + B_k in block b(k)
        nb = len(self.starts)
        nV = nb * nu
        bo = self.block_of
        # one array per stage, [G_k | Gam_k | c_k], so that each step of the recursion is one product
        Z = np.zeros((N, NX, nV + NX + 1))
        Z[0, :, nV:nV + NX] = A[0]
        Z[0, :, -1] = gaps[0]
        Z[0, :, 0:nu] = B[0]
        for k in range(1, N):
            Z[k] = A[k] @ Z[k - 1]
            Z[k, :, -1] += gaps[k]
            Z[k, :, bo[k] * nu:(bo[k] + 1) * nu] += B[k]
        G, Gam, c = Z[:, :, :nV], Z[:, :, nV:nV + NX], Z[:, :, -1]
        rx, jx = self._state_residual(self.X[1:].copy(), Xref)
        Gx, Gamx, cx = self._in_cost_frame(Xref, G, Gam, c)
        Mx = (jx[:, :, None] * Gx).reshape(N * NX, nV)
        Mx0 = (jx[:, :, None] * Gamx).reshape(N * NX, NX)
        r0x = (rx + jx * cx).ravel()
        # power residuals at stages 0..N-1 (dx_0 is the initial-state deviation)
        sp = math.sqrt(self.s.w_power * self.s.sample_time_s) / 100.0
        # P_k depends on x_k (stage k >= 1: the condensed prediction of stage k - 1) and u_k
        Mp = np.zeros((N, nV))
        Mp0 = np.zeros((N, NX))
        r0p = sp * pw.copy()
        Mp0[0] = sp * dPx[0]
        if N > 1:
            Zp = sp * np.einsum("ki,kij->kj", dPx[1:], Z[:-1])
            Mp[1:] = Zp[:, :nV]
            Mp0[1:] = Zp[:, nV:nV + NX]
            r0p[1:] += Zp[:, -1]
        for k in range(N):
            Mp[k, bo[k] * nu:(bo[k] + 1) * nu] += sp * dPu[k]
        M = np.vstack([Mx, Mp])
        Md0 = np.vstack([Mx0, Mp0])
        r0 = np.concatenate([r0x, r0p])
        # control effort (diagonal, summed over each block) and rate (D T, fixed)
        su = math.sqrt(self.s.w_control * self.s.sample_time_s) / self.scale
        Su = np.tile(su, N)
        Uref = np.zeros((N, nu)) if Uref is None else Uref
        ru = Su * (self.U - Uref).ravel()
        sr = math.sqrt(self.s.w_rate * self.s.sample_time_s) / (self.scale * self.s.sample_time_s)
        Sr = np.tile(sr, N)
        Ubar = self.U.ravel()
        rr = Sr * (self.D @ Ubar - np.concatenate([self.u_prev, np.zeros((N - 1) * nu)]))
        if getattr(self, "_H_const", None) is None:   # effort and rate Hessians: fixed by the settings
            SrD = Sr[:, None] * self.DT
            su2 = np.add.reduceat((Su**2).reshape(N, nu), self.starts, axis=0).ravel()
            self._H_const = np.diag(su2) + SrD.T @ SrD
            self._SrD_T = SrD.T.copy()
        g_u = np.add.reduceat((Su * ru).reshape(N, nu), self.starts, axis=0).ravel()
        nz = self.nzv
        H = np.zeros((nz, nz))
        H[:nV, :nV] = M.T @ M + self._H_const
        H[nV:, nV:] = self.s.w_slack * np.eye(self.n_slack)
        g_fixed = np.zeros(nz)
        g_fixed[:nV] = M.T @ r0 + g_u + self._SrD_T @ rr
        g_fixed[nV:] = self.s.w_slack_linear
        g_dx0 = np.zeros((nz, NX))
        g_dx0[:nV] = M.T @ Md0
        # soft roll/pitch rows: +/- (xbar + dx) - s <= lim for roll (3) and pitch (4)
        As = np.zeros((self.n_soft, nz))
        As0 = np.zeros((self.n_soft, NX))
        sg = np.array([1.0, -1.0, 1.0, -1.0])
        js = np.array([3, 3, 4, 4])
        As[:, :nV] = (sg[None, :, None] * G[:, js, :]).reshape(self.n_soft, nV)
        As0[:] = (sg[None, :, None] * Gam[:, js, :]).reshape(self.n_soft, NX)
        As[np.arange(self.n_soft), nV + np.tile([0, 0, 1, 1], N)] = -1.0
        bs = (self.s.soft_roll_pitch_rad - sg[None, :] * (self.X[1:, js] + c[:, js])).ravel()
        self._prep = dict(H=H, g_fixed=g_fixed, g_dx0=g_dx0, As=As, As0=As0, bs=bs,
                          cost0=float(r0 @ r0 + ru @ ru + rr @ rr), G=G, Gam=Gam, c=c, Pm=Pm, gaps=gaps)
        self._t_lin = t_lin
        return time.perf_counter() - t0

    # ------------------------------------------------------------------ feedback
    def _solve_qp(self, dx0: np.ndarray, reg: np.ndarray | None = None):
        """The QP in (dV, slack), its Hessian plus ``reg`` if given (converged mode's
        Levenberg-Marquardt term); returns (ok, z in V, status, seconds)."""
        p = self._prep
        nU = self.N * self.nu
        g = p["g_fixed"] + p["g_dx0"] @ dx0
        Ub = self.U.ravel()
        # box bounds of each block: the tightest over its stages
        L = (self.lo[None, :] - self.U)
        Hh = (self.hi[None, :] - self.U)
        lo = np.maximum.reduceat(L, self.starts, axis=0).ravel()
        hi = np.minimum.reduceat(Hh, self.starts, axis=0).ravel()
        lbx = np.concatenate([lo, np.zeros(self.n_slack)])
        ubx = np.concatenate([hi, np.full(self.n_slack, np.inf)])
        # octagon and rate rows on U + T dV
        Af = self.A_fixed
        oct_rows = Af[:self.n_oct, :nU] @ Ub if self.n_oct else np.zeros(0)
        rate_rows = Af[self.n_oct:, :nU] @ Ub
        rate_rows[:self.nu] -= self.u_prev
        rlim = np.tile(self.rate * self.s.sample_time_s, self.N)
        lba = np.concatenate([-self.oct_bound - oct_rows, -rlim - rate_rows, np.full(self.n_soft, -np.inf)])
        uba = np.concatenate([self.oct_bound - oct_rows, rlim - rate_rows, p["bs"] - p["As0"] @ dx0])
        # infeasible rate/box combinations (after a fault or a fallback) are relaxed to the box
        lba = np.minimum(lba, uba)
        keep = self.row_keep
        A = np.vstack([self.A_fixed_v, p["As"][self.soft_keep]])
        lba, uba = lba[keep], uba[keep]
        H = p["H"] if reg is None else p["H"] + reg
        t0 = time.perf_counter()
        if self.dqp is not None:
            ok, z, status = self.dqp.solve(H, g, A, lba, uba, lbx, ubx)
            return ok, z, status, time.perf_counter() - t0
        sol = self.qp(h=H, g=g, a=A, lba=lba, uba=uba, lbx=lbx, ubx=ubx)
        dt = time.perf_counter() - t0
        stats = self.qp.stats()
        z = np.array(sol["x"]).ravel()
        ok = bool(stats.get("success", False)) and np.all(np.isfinite(z))
        return ok, z, str(stats.get("return_status", "")), dt

    def feedback(self, x_hat: np.ndarray) -> tuple[np.ndarray | None, StepInfo]:
        """One QP with the new estimate; updates the plan and returns u_0 (Cartesian)."""
        t0 = time.perf_counter()
        dx0 = np.asarray(x_hat, float) - self.X[0]
        dx0[5] = math.remainder(dx0[5], 2 * math.pi)
        ok, z, status, qp_s = self._solve_qp(dx0)
        info = StepInfo(ok, status, 1, 0.0, 0.0, qp_s, self._t_lin)
        if not ok:
            info.feedback_s = time.perf_counter() - t0
            return None, info
        p = self._prep
        nV = len(self.starts) * self.nu
        dU = (self.Tf[:self.N * self.nu, :nV] @ z[:nV]).reshape(self.N, self.nu)
        dX = (p["Gam"] @ dx0) + (p["G"] @ z[:nV]) + p["c"]
        self.X[0] = np.asarray(x_hat, float)
        self.X[1:] = self.X[1:] + dX
        self.U = np.clip(self.U + dU, self.lo, self.hi)
        info.cost = p["cost0"]
        info.feedback_s = time.perf_counter() - t0
        return self.U[0].copy(), info

    def set_cp_fault(self, index: int) -> None:
        """The controller is told that CP ``index`` is stuck at zero speed from now on."""
        # a small box, not lo == hi: DAQP reports equal bounds as a failure (measured); the
        # model multiplies the stuck CP out, so the controls left there do nothing
        r = FAULT_BOX_RAD_S
        for i in self.m.cp_slots[index]:
            self.lo[i], self.hi[i] = -r, r
            self.U[:, i] = 0.0
            self.u_prev[i] = 0.0   # the rotor is stopped: no rate constraint from its last command
        self.omega_max[index] = r
        self.health[index] = 0.0
        self._const_rows()

    def shift(self, P_last: np.ndarray | None = None):
        """Move the plan one sample on (the last control repeated, the last state propagated)."""
        self.X[:-1] = self.X[1:]
        self.U[:-1] = self.U[1:]
        if self.dqp is not None:
            self.dqp.shift(self._var_perm, self._row_perm)
        p = P_last if P_last is not None else self.m.stage_parameters(np.zeros(3), np.zeros(3))
        self.X[-1] = np.array(self.m.step(self.X[-2], self.U[-1], p)).ravel()

    def control(self, x_hat, P, Xref, Uref=None) -> tuple[np.ndarray | None, StepInfo]:
        """Preparation and feedback in one call (RTI), or SQP to convergence."""
        prep_s = self.prepare(P, Xref, Uref)
        u, info = self.feedback(x_hat)
        info.prep_s = prep_s
        if self.s.mode == "converged" and info.ok:
            u = self._converge(x_hat, P, Xref, Uref, info)
        if info.ok:
            self.u_prev = u.copy()
        return u, info

    # ------------------------------------------------------------------ converged mode
    def _converge(self, x_hat, P, Xref, Uref, info: StepInfo) -> np.ndarray:
        """Iterate the SQP from the RTI step to ``sqp_tol``, globalised.

        Each step solves the Gauss-Newton QP with a Levenberg-Marquardt term lambda diag(1 /
        scale^2) on the control moves (lambda adapted to how well the QP predicted the
        merit's decrease: a trust region in effect) and is accepted by a backtracking
        (Armijo) line search on the l1 exact-penalty merit function of the shooting
        constraints, phi = f + mu sum |F(x_k, u_k) - x_{k+1}| (Nocedal and Wright 2006, Secs.
        10.3, 18.3); the initial-state constraint is met exactly (X_0 = x_hat) after the
        first step. Converged when no shooting gap exceeds ``sqp_tol`` and the full
        Gauss-Newton step (lambda = 0) moves no control by more than ``sqp_tol`` of its scale
        or would lower the objective by no more than ``sqp_tol`` of it (at least of 1): the
        Newton decrement test (Boyd and Vandenberghe 2004, Sec. 9.5.1), since with redundant
        actuators the plan's controls lie in a valley that the objective barely sees."""
        s = self.s
        info.converged = False
        mu, lam = 1.0, LM_INITIAL
        Uref = np.zeros((self.N, self.nu)) if Uref is None else Uref
        nV = len(self.starts) * self.nu
        D = np.zeros((self.nzv, self.nzv))
        D[np.arange(nV), np.arange(nV)] = np.tile(1.0 / self.scale**2, len(self.starts))
        for it in range(1, s.max_sqp_iter):
            info.prep_s += self.prepare(P, Xref, Uref)
            t0 = time.perf_counter()
            p = self._prep
            if np.max(np.abs(p["gaps"])) < s.sqp_tol:
                ok, z, status, qp_s = self._solve_qp(np.zeros(NX))    # the full step: converged?
                info.qp_s += qp_s
                dU = (self.Tf[:self.N * self.nu, :nV] @ z[:nV]).reshape(self.N, self.nu)
                f0 = self.merit_cost(self.X, self.U, p["Pm"], Xref, Uref)
                decrement = f0 - (0.5 * p["cost0"] + float(0.5 * z @ p["H"] @ z + p["g_fixed"] @ z))
                if ok and (np.max(np.abs(dU / self.scale)) < s.sqp_tol or decrement <= s.sqp_tol * max(1.0, f0)):
                    info.converged = True
                    info.iterations = it
                    info.feedback_s += time.perf_counter() - t0
                    break
            ok, z, status, qp_s = self._solve_qp(np.zeros(NX), lam * D)
            info.qp_s += qp_s
            info.iterations = it + 1
            if not ok:
                info.ok, info.qp_status = False, status
                break
            dU = (self.Tf[:self.N * self.nu, :nV] @ z[:nV]).reshape(self.N, self.nu)
            dX = p["G"] @ z[:nV] + p["c"]
            gap_l1 = float(np.sum(np.abs(p["gaps"])))
            f0 = self.merit_cost(self.X, self.U, p["Pm"], Xref, Uref)
            model = 0.5 * p["cost0"] + float(0.5 * z @ p["H"] @ z + p["g_fixed"] @ z)
            # penalty large enough that the step is a descent direction of the merit (N&W 18.36)
            if gap_l1 > 0:
                mu = max(mu, 1.1 * (model - f0) / (0.5 * gap_l1))
            phi0 = f0 + mu * gap_l1
            pred = phi0 - model                  # the model's reduction (its gaps are closed)
            alpha, accepted = 1.0, False
            while alpha >= s.line_search_min_step:
                Xt = self.X.copy()
                Xt[1:] += alpha * dX
                Ut = np.clip(self.U + alpha * dU, self.lo, self.hi)
                phi = self.merit(Xt, Ut, p["Pm"], Xref, Uref, mu)
                if alpha == 1.0:
                    rho = (phi0 - phi) / pred if pred > 0 else -1.0
                    lam = max(lam / 3.0, LM_MIN) if rho > 0.75 else (lam * 4.0 if rho < 0.25 else lam)
                if phi <= phi0 - 1e-4 * alpha * max(pred, 0.0):
                    accepted = True
                    break
                alpha *= 0.5
            info.feedback_s += time.perf_counter() - t0
            if not accepted:
                break                            # no descent on the merit: stop, not converged
            self.X, self.U = Xt, Ut
            info.step_length = alpha
        return self.U[0].copy()

    def merit_cost(self, X, U, Pm, Xref, Uref) -> float:
        """The NMPC's objective at a plan (X, U): the least-squares terms as the QP weighs them
        (half the squared residuals) and the soft tilt limits' slack cost at the slack the
        plan needs."""
        N, nu, s = self.N, self.nu, self.s
        rx, _ = self._state_residual(X[1:].copy(), Xref)
        sp = math.sqrt(s.w_power * s.sample_time_s) / 100.0
        pw = np.array(self._power_map(X[:-1].T, U.T, Pm.T)).ravel()
        su = math.sqrt(s.w_control * s.sample_time_s) / self.scale
        ru = su[None, :] * (U - Uref)
        sr = math.sqrt(s.w_rate * s.sample_time_s) / (self.scale * s.sample_time_s)
        dU = np.diff(np.vstack([self.u_prev, U]), axis=0)
        rr = sr[None, :] * dU
        soft = self.soft_keep.reshape(N, 4)[:, 0]
        slack = np.maximum(0.0, np.abs(X[1:, 3:5][soft]).max(axis=0) - s.soft_roll_pitch_rad)
        return float(0.5 * (np.sum(rx**2) + sp**2 * np.sum(pw**2) + np.sum(ru**2) + np.sum(rr**2))
                     + np.sum(0.5 * s.w_slack * slack**2 + s.w_slack_linear * slack))

    def merit(self, X, U, Pm, Xref, Uref, mu: float) -> float:
        """l1 exact-penalty merit: objective + mu * sum |F(x_k, u_k) - x_{k+1}|."""
        Xn = np.array(self._step_map(X[:-1].T, U.T, Pm.T)).T
        return self.merit_cost(X, U, Pm, Xref, Uref) + mu * float(np.sum(np.abs(Xn - X[1:])))

    @property
    def _step_map(self):
        if getattr(self, "_step_map_f", None) is None:
            self._step_map_f = self.m.step.map(self.N)
        return self._step_map_f

    @property
    def _power_map(self):
        if getattr(self, "_power_map_f", None) is None:
            self._power_map_f = self.m.power.map(self.N)
        return self._power_map_f
