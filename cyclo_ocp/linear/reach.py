"""Controllability and observability of a linearised vehicle, measured, not only ranked.

The finite-horizon controllability Gramian

    W_c(T) = int_0^T e^{A t} B B^T e^{A^T t} dt

exists for any A (the vehicle has pure integrators and, at speed, an unstable pitch
mode, so the infinite-horizon Gramian does not). It is computed by Van Loan's block
exponential over a short step and doubling (Van Loan 1978, "Computing integrals involving the matrix exponential",
IEEE TAC 23(3)): expm([[-A, B B^T], [0, A^T]] T) = [[F11, G12], [0, F22]] gives
W_c(T) = F22^T G12. The same with (A^T, C^T) gives the observability Gramian.

Everything is computed in Bryson-scaled coordinates (one unit = one acceptable
deviation of a state or control), so the numbers compare across states:

- ``reach[state]`` = sqrt(T e_k^T W_c e_k): the largest displacement of state k, in
  acceptable deviations, that inputs with an rms of one acceptable deviation can make
  in T seconds (the minimum-energy control problem, e.g. Kailath 1980, Sec. 2.3);
- the rank counts the Gramian's eigen-directions that can be moved by at least
  ``threshold`` acceptable deviations in that way (they span the reachable subspace R);
  the condition number is the ratio of the extreme eigenvalues (of the whole Gramian,
  and of its reachable part);
- ``fraction[state]`` = ||P_R e_k||, the share of the state's own direction that lies in
  R: 1 when the state can be moved on its own, 0 when no input reaches it (a state
  that only moves as a by-product of another, like sway through the roll-sway inertia
  coupling of a hovering CP vehicle, scores near 0 although its ``reach`` is not 0).
  A state counts as controllable when its fraction is at least 0.5.
The Kalman matrix rank [B, AB, ..., A^11 B] with numpy's default tolerance is given
too, as the textbook test (it is badly conditioned for 12 states, hence the Gramian).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ..names import STATES

HORIZON_S = 20.0     # s: a manoeuvre's time scale
THRESHOLD = 1e-2     # acceptable deviations: below this a direction counts as unreachable


def gramian(A: np.ndarray, B: np.ndarray, horizon: float = HORIZON_S, doublings: int = 10) -> np.ndarray:
    """Finite-horizon controllability Gramian W_c(T).

    Van Loan's block exponential over a short step h = T / 2^k (where it suffers no
    cancellation), then doubling: W(2t) = W(t) + Phi(t) W(t) Phi(t)^T, Phi(2t) = Phi(t)^2.
    """
    n = A.shape[0]
    h = horizon / 2**doublings
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = B @ B.T
    M[n:, n:] = A.T
    E = expm(M * h)
    Phi = E[n:, n:].T          # e^{A h}
    W = Phi @ E[:n, n:]        # Van Loan: W(h) = F22^T G12
    for _ in range(doublings):
        W = W + Phi @ W @ Phi.T
        Phi = Phi @ Phi
    return 0.5 * (W + W.T)


@dataclass
class Reachability:
    """Gramian-based controllability (or, for (A^T, C^T), observability) figures."""

    rank: int
    kalman_rank: int
    condition: float
    condition_reachable: float
    reach: dict
    fraction: dict
    eigenvalues: np.ndarray

    @property
    def controllable(self) -> dict:
        """state column -> whether the state's own direction is (mostly) reachable."""
        return {k: bool(v >= 0.5) for k, v in self.fraction.items()}

    def to_dict(self) -> dict:
        return {"rank": self.rank, "kalman_rank": self.kalman_rank, "gramian_condition": self.condition,
                "gramian_condition_reachable": self.condition_reachable, "reach": self.reach,
                "fraction": self.fraction, "per_state": self.controllable,
                "horizon_s": HORIZON_S, "threshold": THRESHOLD}


def kalman_rank(A: np.ndarray, B: np.ndarray) -> int:
    """Rank of [B, AB, ..., A^(n-1) B] (numpy's SVD tolerance)."""
    blocks, Ak = [], B
    for _ in range(A.shape[0]):
        blocks.append(Ak)
        Ak = A @ Ak
    return int(np.linalg.matrix_rank(np.hstack(blocks)))


def reachability(A_s: np.ndarray, B_s: np.ndarray, horizon: float = HORIZON_S,
                 threshold: float = THRESHOLD) -> Reachability:
    """Controllability figures of scaled (A_s, B_s) over ``horizon`` seconds."""
    W = gramian(A_s, B_s, horizon)
    ev, V = np.linalg.eigh(W)
    ev = np.clip(ev, 0.0, None)
    reachable = np.sqrt(ev * horizon) >= threshold
    frac = np.linalg.norm(V[:, reachable], axis=1)
    top = ev.max() if ev.size else 0.0
    cond = top / ev.min() if ev.min() > 0 else float("inf")
    cond_r = top / ev[reachable].min() if reachable.any() else float("nan")
    reach = {STATES[k].column: float(np.sqrt(max(W[k, k], 0.0) * horizon)) for k in range(A_s.shape[0])}
    fraction = {STATES[k].column: float(frac[k]) for k in range(A_s.shape[0])}
    return Reachability(int(reachable.sum()), kalman_rank(A_s, B_s), float(cond), float(cond_r), reach,
                        fraction, ev)


def reach_by_group(A_s: np.ndarray, B_s: np.ndarray, groups: dict[str, list[int]],
                   horizon: float = HORIZON_S) -> dict:
    """For each actuator group alone, the controllable fraction of every state (module docstring)."""
    return {g: reachability(A_s, B_s[:, cols], horizon).fraction for g, cols in groups.items() if cols}

