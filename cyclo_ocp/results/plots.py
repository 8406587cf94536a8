"""PNG plots of a trajectory: plan and side views, attitude, speeds, controls, power."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path: Path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _legend_outside(ax) -> None:
    """Legend to the right of the axes, where it can never cover the data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def _min_span(ax, east, north, span: float) -> None:
    """Keep at least ``span`` metres visible on each plan-view axis, so that a track of
    a metre (a heave's surge advance) is seen at a readable scale around the hull."""
    ranges = [(float(np.min(d)), float(np.max(d))) for d in (east, north)]
    if max(hi - lo for lo, hi in ranges) >= span:
        return
    half = 0.6 * span
    (e0, e1), (n0, n1) = ranges
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(0.5 * (e0 + e1) - half, 0.5 * (e0 + e1) + half)
    ax.set_ylim(0.5 * (n0 + n1) - half, 0.5 * (n0 + n1) + half)


def plot_trajectory(tr, model, out_dir: Path, title: str = "", extra_tracks=()) -> list[str]:
    """Write plan.png, depth.png, attitude.png, speeds.png, controls.png (and power.png)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    t, X = tr.t, tr.x
    files = []

    fig, ax = plt.subplots(figsize=(7.5, 6))
    ax.plot(X[:, 1], X[:, 0], label=title or "track")
    for label, xy in extra_tracks:
        ax.plot(xy[:, 1], xy[:, 0], "--", label=label)
    step = max(1, len(t) // 12)
    L = model.config.hull.length_m.value
    for k in range(0, len(t), step):
        psi = X[k, 5]
        ax.plot([X[k, 1] - 0.5 * L * np.sin(psi), X[k, 1] + 0.5 * L * np.sin(psi)],
                [X[k, 0] - 0.5 * L * np.cos(psi), X[k, 0] + 0.5 * L * np.cos(psi)], "k-", lw=2, alpha=0.4)
    ax.set_xlabel("east y (m)")
    ax.set_ylabel("north x (m)")
    ax.set_aspect("equal", adjustable="datalim")
    _min_span(ax, X[:, 1], X[:, 0], L)
    ax.set_title("plan view" + (f": {title}" if title else ""))
    ax.grid(True)
    _legend_outside(ax)
    _save(fig, out_dir / "plan.png")
    files.append("plan.png")

    fig, ax = plt.subplots(2, 1, figsize=(8.5, 6))
    ax[0].plot(t, X[:, 2])
    ax[0].invert_yaxis()
    ax[0].set_ylabel("depth z (m)")
    ax[0].set_xlabel("time (s)")
    ax[0].set_title("depth over time")
    ax[0].grid(True)
    horiz = np.hypot(X[:, 0] - X[0, 0], X[:, 1] - X[0, 1])
    ax[1].plot(horiz, X[:, 2])
    ax[1].invert_yaxis()
    ax[1].set_xlabel("horizontal distance from start (m)")
    ax[1].set_ylabel("depth z (m)")
    ax[1].set_aspect("equal", adjustable="datalim")
    ax[1].set_title("depth against distance travelled")
    ax[1].grid(True)
    _save(fig, out_dir / "depth.png")
    files.append("depth.png")

    fig, ax = plt.subplots(figsize=(8.5, 4))
    for k, name in ((3, "roll"), (4, "pitch"), (5, "yaw")):
        ax.plot(t, np.degrees(np.unwrap(X[:, k]) if k == 5 else X[:, k]), label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angle (deg)")
    ax.set_title("attitude (zyx Euler angles)")
    ax.grid(True)
    _legend_outside(ax)
    _save(fig, out_dir / "attitude.png")
    files.append("attitude.png")

    fig, ax = plt.subplots(2, 1, figsize=(8.5, 6))
    for k, name in ((6, "surge u"), (7, "sway v"), (8, "heave w")):
        ax[0].plot(t, X[:, k], label=name)
    for k, name in ((9, "roll rate p"), (10, "pitch rate q"), (11, "yaw rate r")):
        ax[1].plot(t, np.degrees(X[:, k]), label=name)
    ax[0].set_ylabel("speed (m/s)")
    ax[0].set_title("body-frame velocities")
    ax[1].set_ylabel("rate (deg/s)")
    ax[1].set_title("body-frame angular rates")
    for a in ax:
        a.grid(True)
        _legend_outside(a)
        a.set_xlabel("time (s)")
    _save(fig, out_dir / "speeds.png")
    files.append("speeds.png")

    fig, ax = plt.subplots(2, 1, figsize=(9.5, 6))
    for j, c in enumerate(model.channels):
        a = ax[1] if c.unit == "rad_s" else ax[0]
        if c.name.endswith("_phase"):
            continue
        a.plot(t, tr.u[:, j] / c.to_si, label=c.key)
    phases = [(j, c) for j, c in enumerate(model.channels) if c.name.endswith("_phase")]
    if phases:
        a2 = ax[0].twinx()
        for j, c in phases:
            a2.plot(t, np.degrees(tr.u[:, j]) % 360, ":", label=c.key)
        a2.set_ylabel("CP phase (deg, dotted)")
        a2.set_ylim(0, 360)
        a2.legend(loc="upper left", bbox_to_anchor=(1.12, 0.45), fontsize=7, frameon=False)
    ax[0].set_ylabel("plane deflection (deg)")
    ax[0].set_title("planes" + (" and CP phases" if phases else ""))
    ax[1].set_ylabel("shaft speed (rpm)")
    ax[1].set_title("propulsors")
    for a in ax:
        a.grid(True)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper left", bbox_to_anchor=(1.12 if (phases and a is ax[0]) else 1.01, 1.0),
                     fontsize=7, frameon=False)
        a.set_xlabel("time (s)")
    _save(fig, out_dir / "controls.png")
    files.append("controls.png")

    if tr.power.size:
        fig, ax = plt.subplots(figsize=(8.5, 4))
        for j, name in enumerate(tr.power_names):
            ax.plot(t, tr.power[:, j], label=name)
        ax.plot(t, tr.power.sum(axis=1), "k--", label="total")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("shaft power (W)")
        ax.set_title("shaft power per propulsor")
        ax.grid(True)
        _legend_outside(ax)
        _save(fig, out_dir / "power.png")
        files.append("power.png")
    return files
