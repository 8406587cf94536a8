"""Modes of a linearised vehicle: eigenvalues, damping, natural frequency, dominant states,
and how strongly each actuator group excites each mode.

For A = V diag(lambda) V^-1 with left eigenvectors w_i (rows of V^-1):

- natural frequency wn = |lambda|, damping zeta = -Re(lambda) / |lambda|;
- participation factor of state k in mode i, p_ki = |V_ki W_ik| (Perez-Arriaga, Verghese
  and Schweppe 1982), normalised so that a mode's factors sum to one;
- modal input coupling of an actuator group g, |w_i^H B_g| / ||w_i|| (the PBH test made
  quantitative: zero means the group cannot reach the mode; Hamdan and Nayfeh 1989),
  computed in Bryson-scaled coordinates so that states and inputs compare.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..names import STATE_INDEX, STATES

# Positions and heading feed nothing back (no hydrostatic or current term depends on them),
# so A = [[0, A_kd], [0, A_dd]] in (kinematic, dynamic) order: they add four eigenvalues at
# 0 (a Jordan block when the heading turns into cross-track motion at speed) and the
# modes proper are those of A_dd.
KINEMATIC = [STATE_INDEX[k] for k in ("x_m", "y_m", "depth_m", "heading_deg")]
DYNAMIC = [k for k in range(len(STATES)) if k not in KINEMATIC]


@dataclass
class Mode:
    """One eigenvalue (one of each complex pair)."""

    eigenvalue: complex
    natural_frequency_rad_s: float
    damping: float
    dominant_states: list[str]
    participation: dict
    input_coupling: dict

    @property
    def stable(self) -> bool:
        return self.eigenvalue.real < 0


def scaled(A: np.ndarray, B: np.ndarray, state_scale: np.ndarray, input_scale: np.ndarray):
    """A and B in coordinates where one unit is one acceptable deviation (Bryson's scales)."""
    Sx = np.diag(state_scale)
    Sx_inv = np.diag(1.0 / state_scale)
    return Sx_inv @ A @ Sx, Sx_inv @ B @ np.diag(input_scale)


def damping_and_frequency(lam: complex) -> tuple[float, float]:
    """(wn, zeta) of one eigenvalue; zeta is NaN for a pole at the origin."""
    wn = abs(lam)
    return wn, (-lam.real / wn if wn > 1e-12 else float("nan"))


def modes(A: np.ndarray, B: np.ndarray, groups: dict[str, list[int]], state_scale: np.ndarray,
          input_scale: np.ndarray, n_dominant: int = 3, share: float = 0.15) -> list[Mode]:
    """The modes of the dynamic states of (A, B) (attitude and velocities), slowest first.

    Parameters
    ----------
    A, B : continuous-time linearisation (SI)
    groups : actuator groups, name -> column indices of B
    state_scale, input_scale : acceptable deviations (SI) for the scaled coupling measure
    n_dominant : at most this many dominant states are named per mode
    share : a state is dominant when its participation is at least this share
    """
    As, Bs = scaled(A, B, state_scale, input_scale)
    As, Bs = As[np.ix_(DYNAMIC, DYNAMIC)], Bs[DYNAMIC, :]
    names = [STATES[k].column for k in DYNAMIC]
    lam, V = np.linalg.eig(As)
    W = np.linalg.inv(V)   # rows: left eigenvectors, normalised so that W V = I
    out = []
    for i in np.argsort(np.abs(lam) + 1e-9 * np.arange(len(lam))):
        if lam[i].imag < -1e-12:
            continue  # one of each complex pair
        p = np.abs(V[:, i] * W[i, :])
        p = p / p.sum()
        order = np.argsort(-p)
        dominant = [names[k] for k in order[:n_dominant] if p[k] >= share] or [names[order[0]]]
        w = W[i, :]
        coupling = {g: float(np.linalg.norm(w.conj() @ Bs[:, cols]) / np.linalg.norm(w)) if cols else 0.0
                    for g, cols in groups.items()}
        wn, zeta = damping_and_frequency(complex(lam[i]))
        out.append(Mode(complex(lam[i]), wn, zeta, dominant,
                        {names[k]: float(p[k]) for k in order[:n_dominant]}, coupling))
    return out


def mode_rows(mode_list: list[Mode]) -> list[dict]:
    """Modes as JSON-ready rows (eigenvalue split into real and imaginary parts)."""
    return [{"real": m.eigenvalue.real, "imag": m.eigenvalue.imag, "natural_frequency_rad_s": m.natural_frequency_rad_s,
             "damping": m.damping, "stable": m.stable, "dominant_states": m.dominant_states,
             "participation": m.participation, "input_coupling": m.input_coupling} for m in mode_list]


def eigenvalue_rows(lam: np.ndarray) -> list[dict]:
    """Eigenvalues (one of each pair) with natural frequency and damping, slowest first."""
    rows = []
    for l in sorted(np.asarray(lam, complex), key=lambda z: (abs(z), -z.imag)):
        if l.imag < -1e-12:
            continue
        wn, zeta = damping_and_frequency(complex(l))
        rows.append({"real": float(l.real), "imag": float(l.imag), "natural_frequency_rad_s": wn, "damping": zeta})
    return rows
