"""Plots of a study: each figure against the axes, crossovers between two designs, Pareto fronts."""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .analysis import OK_STATUSES, number_or_none, series  # noqa: E402

HEADLINE = ("objective", "final_time_s", "energy_Wh", "figures.time_s", "figures.energy_Wh", "figures.area_m2",
            "figures.advance_m", "solve_time_s", "iterations")


def label_of(key: str) -> str:
    """``figures.area_m2`` -> ``area [m^2]`` (the unit from the key's suffix)."""
    name = key.split(".")[-1] if not key.split(".")[-1].isdigit() else key
    for suffix, unit in (("_deg_s", "deg/s"), ("_m_s", "m/s"), ("_m2", "m^2"), ("_deg", "deg"), ("_rpm", "rpm"),
                         ("_Wh", "Wh"), ("_W", "W"), ("_m", "m"), ("_s", "s")):
        if name.endswith(suffix):
            return f"{name[: -len(suffix)]} [{unit}]"
    return key


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def numeric_axes(rows: list[dict], axis_keys: list[str]) -> list[str]:
    return [k for k in axis_keys if k != "base" and
            all(number_or_none(r.get(k)) is not None for r in rows if r.get("role", "point") == "point")]


def plot_figures(rows: list[dict], axis_keys: list[str], figures: list[str], out_dir: Path) -> list[str]:
    """One PNG per figure: against the first numeric axis, one line per value of the other axes.

    Failed points are left out of the lines and marked with a cross at the bottom of the axes.
    """
    pts = [r for r in rows if r.get("role", "point") == "point"]
    num = numeric_axes(pts, axis_keys)
    x_key = num[0] if num else "point"
    others = [k for k in axis_keys if k != x_key]
    groups = []
    for r in pts:
        g = tuple((k, r.get(k if k != "base" else "name")) for k in others)
        if g not in groups:
            groups.append(g)
    written = []
    for fig_key in figures:
        if not any(number_or_none(r.get(fig_key)) is not None for r in pts):
            continue
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for g in groups:
            where = {(k if k != "base" else "name"): v for k, v in g}
            x, y = series(pts, x_key, fig_key, where)
            text = ", ".join(f"{v}" if k == "base" else f"{k}={v}" for k, v in g) or fig_key
            line, = ax.plot(x, y, "o-", label=text)
            bad = [number_or_none(r.get(x_key)) for r in pts if all(r.get(k) == v for k, v in where.items())
                   and r.get("status") not in OK_STATUSES]
            if bad:
                ax.plot(bad, [0] * len(bad), "x", color=line.get_color(), transform=ax.get_xaxis_transform(),
                        clip_on=False, markersize=9)
        ax.set_xlabel(label_of(x_key))
        ax.set_ylabel(label_of(fig_key))
        ax.grid(alpha=0.3)
        if len(groups) > 1:
            ax.legend(fontsize=8)
        ax.set_title(f"{fig_key} (x: failed point)", fontsize=9)
        name = f"{_safe(fig_key)}.png"
        fig.tight_layout()
        fig.savefig(Path(out_dir) / name, dpi=110)
        plt.close(fig)
        written.append(name)
    return written


def plot_crossover(rows: list[dict], results: list[dict], by_label: dict, out_path: Path, title: str = "") -> str:
    """One panel per compared figure, both designs against the axis, crossovers as vertical lines."""
    n = len(results)
    fig, axes = plt.subplots(1, n, figsize=(4.3 * n, 3.8), squeeze=False)
    for ax, res in zip(axes[0], results):
        for design in res["designs"]:
            x, y = series(rows, res["axis"], res["figure"], {"base": design})
            ax.plot(x, y, "o-", label=by_label.get(design, design))
        for c in res["crossovers"]:
            ax.axvline(c, color="k", ls="--", lw=1)
            ax.annotate(f"{c:.2g}", (c, 1.0), xycoords=("data", "axes fraction"), ha="center", va="bottom",
                        fontsize=8)
        ax.set_xlabel(label_of(res["axis"]))
        ax.set_ylabel(label_of(res["figure"]))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return Path(out_path).name


def plot_front(front: dict, out_path: Path, title: str = "") -> str:
    """The swept points (front joined), and every reference marked and labelled."""
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    pts = front["points"]
    if pts:
        ax.plot([p["x"] for p in pts], [p["y"] for p in pts], "o", color="0.6", label="swept points")
    if front["front"]:
        ax.plot([p["x"] for p in front["front"]], [p["y"] for p in front["front"]], "o-", color="C0",
                label="Pareto front")
    markers = iter("s^Dv*P")
    for k, ref in enumerate(front["references"]):
        if ref["x"] is None or ref["y"] is None:
            continue
        ax.plot(ref["x"], ref["y"], next(markers, "o"), markersize=9, color=f"C{k + 1}", label=ref["label"])
    ax.set_xlabel(label_of(front["x"]))
    ax.set_ylabel(label_of(front["y"]))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out_path, dpi=110)
    plt.close(fig)
    return Path(out_path).name
