"""Plots of a linear design: poles, closed-loop step and frequency responses, nonlinear recovery.

Every panel has a title, axis labels with units and a legend outside the axes.
"""

from __future__ import annotations

from pathlib import Path

import control
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..names import STATE_INDEX, STATES  # noqa: E402

# references shown in the step and frequency plots, when regulated: (key, step size in SI)
REFERENCES = (("x_m", 0.5), ("depth_m", 0.5), ("heading_deg", np.radians(10.0)), ("y_m", 0.5))


def _finish(fig, ax_list, path: Path) -> str:
    for ax in ax_list:
        ax.grid(True)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.name


def _edge(k: int, values):
    """SI values of state k in its edge unit (deg for angles)."""
    return np.asarray(values) / STATES[k].to_si


def _edge_unit(k: int) -> str:
    key = STATES[k].key
    return "deg" if key.endswith("_deg") else "m"


def plot_poles(open_loop: np.ndarray, continuous: np.ndarray, discrete: np.ndarray, sample_time_s: float,
               out: Path) -> str:
    """s-plane (open loop, continuous LQR) and z-plane (discrete design) poles."""
    fig, ax = plt.subplots(1, 2, figsize=(12, 4.8))
    ax[0].plot(open_loop.real, open_loop.imag, "kx", ms=8, label="open loop")
    ax[0].plot(continuous.real, continuous.imag, "o", mfc="none", label="LQR (continuous)")
    ax[0].axvline(0.0, color="k", lw=0.8)
    ax[0].set_xlabel("real part (1/s)")
    ax[0].set_ylabel("imaginary part (rad/s)")
    ax[0].set_title("poles in the s-plane")
    th = np.linspace(0, 2 * np.pi, 400)
    ax[1].plot(np.cos(th), np.sin(th), "k-", lw=0.8, label="unit circle")
    ax[1].plot(np.exp(open_loop.real * sample_time_s) * np.cos(open_loop.imag * sample_time_s),
               np.exp(open_loop.real * sample_time_s) * np.sin(open_loop.imag * sample_time_s), "kx", ms=8,
               label="open loop, sampled")
    ax[1].plot(discrete.real, discrete.imag, "o", mfc="none", label="discrete LQR/LQI")
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("real part (-)")
    ax[1].set_ylabel("imaginary part (-)")
    ax[1].set_title(f"poles in the z-plane (T = {sample_time_s:g} s)")
    return _finish(fig, ax, out / "poles.png")


def _shown_references(design_states: list[int]) -> list[tuple[int, float]]:
    return [(STATE_INDEX[k], step) for k, step in REFERENCES if STATE_INDEX[k] in design_states]


def plot_steps(cl: control.StateSpace, design_states: list[int], out: Path, duration: float = 60.0) -> str:
    """Linear closed-loop response of each shown state to a step in its own reference."""
    refs = _shown_references(design_states)
    fig, axes = plt.subplots(len(refs), 1, figsize=(9, 2.8 * len(refs)), squeeze=False)
    t = np.linspace(0.0, duration, 1201)
    for ax, (k, step) in zip(axes[:, 0], refs):
        i = design_states.index(k)
        resp = control.step_response(cl, t, input=i, output=i)
        y = np.asarray(resp.outputs).ravel() * step
        ax.plot(t, _edge(k, y), label=f"{STATES[k].symbol} (linear closed loop)")
        ax.axhline(_edge(k, step), color="k", ls=":", label="reference")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{STATES[k].symbol} ({_edge_unit(k)})")
        ax.set_title(f"step of {_edge(k, step):g} {_edge_unit(k)} in the {STATES[k].symbol} reference")
    return _finish(fig, axes[:, 0], out / "step.png")


def plot_frequency(cl: control.StateSpace, design_states: list[int], out: Path) -> str:
    """Bode plot (magnitude and phase) of each shown state's closed-loop response to its reference."""
    refs = _shown_references(design_states)
    w = np.logspace(-3, 1.5, 400)
    fig, ax = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for k, _ in refs:
        i = design_states.index(k)
        resp = control.frequency_response(cl[i, i], w)
        mag = np.abs(np.asarray(resp.complex).ravel())
        ph = np.degrees(np.unwrap(np.angle(np.asarray(resp.complex).ravel())))
        ax[0].semilogx(w, 20 * np.log10(np.maximum(mag, 1e-12)), label=f"{STATES[k].symbol} / ref")
        ax[1].semilogx(w, ph, label=f"{STATES[k].symbol} / ref")
    ax[0].set_ylabel("magnitude (dB)")
    ax[0].set_title("closed-loop frequency response, state over its reference")
    ax[1].set_ylabel("phase (deg)")
    ax[1].set_xlabel("frequency (rad/s)")
    ax[1].set_title("phase")
    return _finish(fig, ax, out / "frequency.png")


def plot_recovery(runs, model, reference: np.ndarray, out: Path) -> str:
    """Nonlinear closed-loop recovery: position and attitude errors, rotor speeds and planes."""
    fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    for run in runs:
        tr = run.trajectory
        e = tr.x - reference[None, :]
        e[:, 3:6] = np.mod(e[:, 3:6] + np.pi, 2 * np.pi) - np.pi
        for k, style in ((0, "-"), (1, "--"), (2, ":")):
            ax[0].plot(tr.t, e[:, k], style, label=f"{STATES[k].symbol}: {run.label}")
        for k, style in ((3, "-"), (4, "--"), (5, ":")):
            ax[1].plot(tr.t, np.degrees(e[:, k]), style, label=f"{STATES[k].symbol}: {run.label}")
    tr = runs[-1].trajectory
    for j, c in enumerate(model.channels):
        if c.unit == "rad_s":
            ax[2].plot(tr.t, tr.u[:, j] / c.to_si, label=c.key)
    ax[0].set_ylabel("position error (m)")
    ax[0].set_title("recovery on the nonlinear model: position error (NED)")
    ax[1].set_ylabel("attitude error (deg)")
    ax[1].set_title("attitude error (roll, pitch, heading)")
    ax[2].set_ylabel("rotor speed (rpm)")
    ax[2].set_xlabel("time (s)")
    ax[2].set_title(f"rotor speeds, {runs[-1].label}")
    return _finish(fig, ax, out / "recovery.png")
