"""The headlines' bands over the CP-model scale factor: a table and a figure for docs/studies.md.

Reads the finished sweeps of ``problems/sweeps/cp_scale_*.yaml`` (their ``points.csv``)
and the station-keeping limits of ``examples/cp_scale_station_keeping.py``
(``limits.json``), and prints one markdown table per headline group (factor -> value,
change against factor 1 in %) and draws ``--figure``: each headline's change against the
factor, the 0.7-1.3 band shaded.

    python examples/cp_scale_bands.py --runs runs/cp_scale --figure docs/img/cp_scale_bands.png

The crossover speeds compare the CP vehicle's points with the fin-steered vehicle's, which
has no CPs and so does not move with the factor: its times and areas are study (a) and
(a')'s (docs/studies.md, rerun 2026-12-18), written below.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

from cyclo_ocp.study.analysis import OK_STATUSES, crossover, number_or_none

FACTOR = "vehicle.cp_thrust_scale"
SPEED = "initial.velocity_m_s.0"
# the fin-steered U-turn (uturn_sp.yaml, 240 rpm screw), study (a)/(a') best of 4 starts
FINS = {0.8: {"final_time_s": 14.9, "figures.area_m2": 136.0},
        1.2: {"final_time_s": 14.3, "figures.area_m2": 135.0},
        1.6: {"final_time_s": 14.0, "figures.area_m2": 133.0},
        2.0: {"final_time_s": 14.5, "figures.area_m2": 136.0}}


# Study (a')'s time crossover from four starts per point (docs/studies.md): the factor-1
# reference of the figure's band when the two-start factor-1 points do not bracket one
TIME_CROSSOVER_4_STARTS = 1.53


def read_rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def ok(row: dict) -> bool:
    return row.get("status") in OK_STATUSES


def headline_values(rows: list[dict], base: str, column: str, factor_key: str = FACTOR) -> dict:
    """{factor: value or None (not solved)} of one base problem."""
    out = {}
    for r in rows:
        if r.get("name") != base:
            continue
        f = number_or_none(r.get(factor_key))
        out[f] = number_or_none(r.get(column)) if ok(r) else None
    return out


def crossover_by_factor(rows: list[dict], column: str) -> dict:
    """{factor: (crossover speed or None, text)} of the CP points against the fins' figures."""
    out = {}
    for f in sorted({number_or_none(r.get(FACTOR)) for r in rows}):
        cp = [dict(r, design="cp") for r in rows if number_or_none(r.get(FACTOR)) == f]
        speeds = [number_or_none(r.get(SPEED)) for r in cp]
        fins = [{"role": "point", "status": "optimal", "design": "fins", SPEED: v, column: FINS[v][column]}
                for v in sorted(FINS) if v in speeds]
        for r in cp:
            r[SPEED] = number_or_none(r.get(SPEED))
        res = crossover(cp + fins, SPEED, "design", column)
        solved = [x["x"] for x in res["compared_at"]]
        if res["crossovers"]:
            out[f] = (res["crossovers"][0], f"{res['crossovers'][0]:.2f}")
        elif not solved:
            out[f] = (None, "not solved")
        elif res["lower_at_start"] == "cp":
            out[f] = (None, f"> {max(solved):g} (CP lower at every solved speed)")
        else:
            out[f] = (None, f"< {min(solved):g} (fins lower at every solved speed)")
        out[f] = out[f] + ([x for x in speeds if x not in solved],)
    return out


def pct(value, ref):
    if value is None or ref is None or ref == 0:
        return None
    return 100.0 * (value / ref - 1.0)


def fmt(v, digits=3):
    return "-" if v is None else f"{v:.{digits}g}"


def table(title: str, series: dict, unit: str, none_text: str = "not solved") -> str:
    """Markdown: factor -> value and change vs 1.0 for each headline of ``series``.

    A factor a headline has no entry for reads "not run"; an entry of None ``none_text``.
    """
    factors = sorted({f for s in series.values() for f in s if f is not None})
    head = "| factor | " + " | ".join(f"{k} ({unit})" if unit else k for k in series) + " |"
    lines = [f"**{title}**", "", head, "|---" * (len(series) + 1) + "|"]
    for f in factors:
        cells = []
        for s in series.values():
            v, ref = s.get(f), s.get(1.0)
            p = pct(v, ref)
            if f not in s:
                cells.append("not run")
                continue
            cells.append(none_text if v is None else (fmt(v, 4) + ("" if f == 1.0 or p is None else f" ({p:+.1f} %)")))
        lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def finished_runs(folder: Path, data: dict) -> list[dict]:
    """Every finished station-keeping run in ``folder`` (the searches' and any run beside them)."""
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from cp_scale_station_keeping import run_point

    runs = []
    for summary in sorted(folder.glob("*_f*/summary.json")):
        what, value, factor = summary.parent.name.rsplit("_", 2)
        runs.append(run_point(folder, float(factor[1:]), what, float(value), data["duration_s"], data["settling_s"]))
    return runs


def station_keeping_runs(runs: list[dict]) -> str:
    """Markdown: every station-keeping run, factor by disturbance: depth RMS and what was missed."""
    lines = []
    for what, label in (("hs_m", "Hs (m), head seas, 0.3 m/s current"), ("current_m_s", "head current (m/s), Hs 1 m")):
        sel = [r for r in runs if r["what"] == what]
        values = sorted({r["value"] for r in sel})
        factors = sorted({r["factor"] for r in sel})
        lines += [f"**Station-keeping runs: {label}; position RMS / depth RMS (m), targets**", "",
                  "| factor | " + " | ".join(f"{v:g}" for v in values) + " |", "|---" * (len(values) + 1) + "|"]
        for f in factors:
            cells = []
            for v in values:
                r = next((r for r in sel if r["factor"] == f and r["value"] == v), None)
                if r is None:
                    cells.append("-")
                    continue
                verdict = "met" if r["targets_met"] else ("missed: " + ", ".join(r["missed"]) if r["missed"]
                                                          else "missed: oscillation")
                cells.append(f"{r['position_error_rms_m']:.3f} / {r['depth_error_rms_m']:.3f}, {verdict}")
            lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def plot(bands: dict, path: Path) -> None:
    """One row per headline: its change against factor 1 at each factor, 0.7-1.3 shaded."""
    import matplotlib.pyplot as plt

    names = list(bands)
    fig, ax = plt.subplots(figsize=(10.5, 0.42 * len(names) + 1.6))
    colours = {0.7: "tab:red", 0.85: "tab:orange", 1.15: "tab:cyan", 1.3: "tab:blue"}
    for i, name in enumerate(names):
        s = bands[name]
        ref = s.get(1.0)
        ch = {f: pct(v, ref) for f, v in s.items() if f != 1.0 and pct(v, ref) is not None}
        if ch:
            lo, hi = min(ch.values()), max(ch.values())
            ax.barh(i, hi - lo, left=lo, height=0.5, color="0.85", zorder=1)
        for f, c in ch.items():
            ax.plot(c, i, "o", color=colours.get(f, "k"), zorder=2,
                    label=f"factor {f:g}" if i == 0 or f not in ax.get_legend_handles_labels()[1] else None)
        missing = [f for f, v in s.items() if v is None]
        if missing:
            what = "beyond the solved speeds" if "crossover" in name else "not solved"
            ax.text(0.99, i, f"{what} at " + ", ".join(f"{f:g}" for f in missing), va="center", fontsize=7,
                    transform=ax.get_yaxis_transform(), ha="right")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("change against factor 1.0 (%)")
    ax.set_title("Headlines with CP force and power scaled together by 0.7-1.3", fontsize=10)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend([uniq[k] for k in sorted(uniq)], sorted(uniq), fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=Path, required=True, help="folder holding the sweeps' output folders and sk/")
    ap.add_argument("--figure", type=Path)
    args = ap.parse_args(argv)
    ocp = read_rows(args.runs / "cp_scale_ocp" / "points.csv")
    bands, out = {}, []
    groups = {"Minimum time": [("uturn", "U-turn time", "final_time_s"), ("uturn", "U-turn energy", "energy_Wh"),
                               ("heave", "heave time", "final_time_s"), ("heave", "heave energy", "energy_Wh")],
              "Minimum energy (fixed time)": [("uturn_energy", "U-turn energy (20.6 s)", "energy_Wh"),
                                              ("heave_energy", "heave energy (6 s)", "energy_Wh")]}
    for title, items in groups.items():
        series = {label: headline_values(ocp, base, col) for base, label, col in items}
        out.append(table(f"{title} (time s, energy Wh)", series, ""))
        bands.update(series)
    for kind, label in (("thrust", "force only"), ("power", "power only")):
        rows = read_rows(args.runs / f"cp_scale_{kind}_only" / "points.csv")
        if rows:
            key = f"vehicle.cp_{kind}_scale"
            series = {}
            for base, name, col in [i for items in groups.values() for i in items]:
                s = headline_values(rows, base, col, key)
                s[1.0] = bands[name].get(1.0)
                series[name] = s
            out.append(table(f"Scaled one at a time: CP {label}", series, ""))
    cross = {}
    for sweep, column, label in (("cp_scale_time_crossover", "final_time_s", "time crossover, CP+screw vs fins"),
                                 ("cp_scale_area_crossover", "figures.area_m2", "area crossover, CPs vs fins")):
        rows = read_rows(args.runs / sweep / "points.csv")
        if rows:
            res = crossover_by_factor(rows, column)
            cross[label] = res
            band = {f: v[0] for f, v in res.items()}
            if column == "final_time_s" and band.get(1.0) is None:
                band[1.0] = TIME_CROSSOVER_4_STARTS
                label += " (1.0: study (a'))"
            bands[f"{label} (m/s)"] = band
    if cross:
        lines = ["**Crossover speeds (m/s)**", "", "| factor | " + " | ".join(cross) + " |",
                 "|---" * (len(cross) + 1) + "|"]
        for f in sorted({f for r in cross.values() for f in r}):
            cells = []
            for res in cross.values():
                v, text, unsolved = res.get(f, (None, "-", []))
                p = pct(v, res.get(1.0, (None,))[0])
                cells.append(text + ("" if f == 1.0 or p is None else f" ({p:+.1f} %)")
                             + (f"; not solved at {', '.join(f'{x:g}' for x in unsolved)} m/s" if unsolved else ""))
            lines.append(f"| {f:g} | " + " | ".join(cells) + " |")
        out.append("\n".join(lines))
    lim = args.runs / "sk" / "limits.json"
    if lim.is_file():
        data = json.loads(lim.read_text())
        names = {"hs_m": "largest Hs held (m)", "current_m_s": "largest head current held (m/s)"}
        series = {names[w]: {float(f): v for f, v in d.items()} for w, d in data["limits"].items()}
        out.append(table(f"Station keeping ({data['duration_s']:g} s runs, {data['settling_s']:g} s settling)",
                         series, "", none_text="none on the grid"))
        runs = finished_runs(lim.parent, data)
        out.append(station_keeping_runs(runs))
        bands.update({f"station keeping: {k}": v for k, v in series.items()})
        bands["station keeping: depth RMS, Hs 2 m (m)"] = {
            r["factor"]: r["depth_error_rms_m"] for r in runs if r["what"] == "hs_m" and r["value"] == 2.0}
    print("\n\n".join(out))
    if args.figure:
        plot({k: v for k, v in bands.items() if any(x is not None for x in v.values())}, args.figure)
        print(f"\nwrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
