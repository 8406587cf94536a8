"""LQR and LQR with integral action on the linearised vehicle, continuous and discrete.

Weights by Bryson's rule (Bryson and Ho 1975, Sec. 5.4; Franklin, Powell and
Emami-Naeini, Sec. 7.6): Q = diag(1 / x_max^2), R = diag(1 / u_max^2), with x_max and
u_max the acceptable deviations of each state and control. Integral action (LQI)
augments the design with xi_dot = x_k - x_k,ref for the chosen states, weighted as
1 / (x_max T_i)^2: an integrated error of one acceptable deviation held for T_i seconds.

The design model keeps the states that are regulated: positions and heading feed
nothing back into the dynamics, so leaving them out is exact (a cruise leaves out the
along-track position, which grows). Inputs are the channels that are not held fixed.

    continuous:  control.lqr(A, B, Q, R)          u = -K [dx; xi]
    discrete:    control.c2d(ss, T, "zoh") then control.dlqr(Ad, Bd, Q, R)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..names import STATE_INDEX, STATES


@dataclass
class LQRDesign:
    """A state-feedback design about a trim.

    Attributes
    ----------
    states : indices (into the 12) of the regulated states
    integral : indices (into the 12) of the states with integral action
    inputs : channel indices the design drives
    K : gain (len(inputs) x (len(states) + len(integral))), SI
    Q, R : weights used
    poles : closed-loop eigenvalues (continuous: s-plane; discrete: z-plane)
    sample_time_s : None for continuous, else the sample time
    """

    states: list[int]
    integral: list[int]
    inputs: list[int]
    K: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    poles: np.ndarray
    sample_time_s: float | None

    @property
    def stable(self) -> bool:
        if self.sample_time_s is None:
            return bool(np.all(self.poles.real < 0))
        return bool(np.all(np.abs(self.poles) < 1))

    @property
    def state_names(self) -> list[str]:
        return [STATES[k].column for k in self.states] + [f"int_{STATES[k].column}" for k in self.integral]


def bryson_weights(max_dev: np.ndarray) -> np.ndarray:
    """Bryson's rule: diag(1 / max_dev^2)."""
    return np.diag(1.0 / np.asarray(max_dev, float) ** 2)


def augmented(A: np.ndarray, B: np.ndarray, states: list[int], integral: list[int], inputs: list[int]):
    """Design matrices [[A_ss, 0], [E, 0]], [[B_s], [0]] of the kept states and their integrals."""
    As = A[np.ix_(states, states)]
    Bs = B[np.ix_(states, inputs)]
    ni = len(integral)
    E = np.zeros((ni, len(states)))
    for r, k in enumerate(integral):
        E[r, states.index(k)] = 1.0
    Aa = np.block([[As, np.zeros((len(states), ni))], [E, np.zeros((ni, ni))]])
    Ba = np.vstack([Bs, np.zeros((ni, len(inputs)))])
    return Aa, Ba


def design_weights(state_dev: np.ndarray, input_dev: np.ndarray, states: list[int], integral: list[int],
                   inputs: list[int], integral_time_s: float):
    """Bryson Q (states, then integrals) and R for the design's signals (deviations in SI)."""
    q = [state_dev[k] for k in states] + [state_dev[k] * integral_time_s for k in integral]
    return bryson_weights(q), bryson_weights([input_dev[j] for j in inputs])


def design_lqr(A: np.ndarray, B: np.ndarray, states: list[int], integral: list[int], inputs: list[int],
               state_dev: np.ndarray, input_dev: np.ndarray, integral_time_s: float = 20.0,
               sample_time_s: float | None = None) -> LQRDesign:
    """Continuous (``sample_time_s`` None) or discrete LQR/LQI about a linearisation.

    Parameters
    ----------
    A, B : continuous-time linearisation (12 x 12, 12 x nu), SI
    states, integral, inputs : see :class:`LQRDesign`
    state_dev, input_dev : acceptable deviations of all 12 states and all channels (SI)
    integral_time_s : Bryson's time for the integral states (s)
    sample_time_s : sample time of the discrete design (zero-order hold)
    """
    import control  # imported when needed (seconds of scipy.signal)

    Aa, Ba = augmented(A, B, states, integral, inputs)
    Q, R = design_weights(state_dev, input_dev, states, integral, inputs, integral_time_s)
    if sample_time_s is None:
        K, _, poles = control.lqr(Aa, Ba, Q, R)
    else:
        sys_d = control.c2d(control.ss(Aa, Ba, np.eye(len(Aa)), np.zeros((len(Aa), len(inputs)))),
                            sample_time_s, method="zoh")
        K, _, poles = control.dlqr(sys_d.A, sys_d.B, Q, R)
    return LQRDesign(list(states), list(integral), list(inputs), np.asarray(K), Q, R, np.asarray(poles),
                     sample_time_s)


def closed_loop_system(A: np.ndarray, B: np.ndarray, design: LQRDesign) -> "control.StateSpace":
    """The linear closed loop from the references of the regulated states to those states.

    u = -K ([x_s; xi] - [r; 0]) with xi_dot = x_int - r_int; continuous, for step and
    frequency responses (the discrete design is shown by its poles).
    """
    import control

    Aa, Ba = augmented(A, B, design.states, design.integral, design.inputs)
    n, ns = len(Aa), len(design.states)
    Acl = Aa - Ba @ design.K
    # reference enters through the proportional part and drives the integrators
    Kx = design.K[:, :ns]
    Bref = np.vstack([B[np.ix_(design.states, design.inputs)] @ Kx, np.zeros((len(design.integral), ns))])
    for r, k in enumerate(design.integral):
        Bref[ns + r, design.states.index(k)] = -1.0
    C = np.hstack([np.eye(ns), np.zeros((ns, n - ns))])
    names = [STATES[k].column for k in design.states]
    return control.ss(Acl, Bref, C, np.zeros((ns, ns)), states=design.state_names,
                      inputs=[f"ref_{s}" for s in names], outputs=names, name="lqr_closed_loop")


def state_indices(keys: list[str]) -> list[int]:
    """Problem-file state keys to indices into the 12, in state order."""
    return sorted(STATE_INDEX[k] for k in keys)
