"""Station-keeping limits against the CP-model scale factor (docs/studies.md, "The CP model's error").

For each factor (CP force and power scaled together, ``vehicle.cp_thrust_scale`` =
``vehicle.cp_power_scale``) the largest head-sea wave height and the largest head current
on a grid that ``problems/station_keeping.yaml`` still holds to its targets, found by
walking the grid from a start value: up while the targets are met, down while missed
(the limits are taken to be monotone in the disturbance). Runs are shortened to
``--duration`` s with ``--settling`` s of settling (the shipped file: 120 s and 30 s), so
the factor-1 limit is recomputed with the same settings.

    python examples/cp_scale_station_keeping.py --out runs/cp_scale_sk --factors 0.7 1.0 1.3

Each run is ``python -m cyclo_ocp.mpc problems/station_keeping.yaml --set ...``; its
summary is kept under ``--out``, and ``limits.json`` collects every run and the limits.
A run already in ``--out`` (summary.json present) is not repeated.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PROBLEM = ROOT / "problems" / "station_keeping.yaml"
# the disturbances searched: wave height (head seas, the shipped 0.3 m/s current) and
# head current (the shipped Hs 1 m sea); values on a grid, start near the factor-1 limit
SEARCHES = {
    "hs_m": {"grid": [1.0, 1.5, 2.0, 2.5, 3.0, 3.5], "start": 2.5,
             "sets": lambda v: [f"mpc.waves.hs_m={v}"]},
    "current_m_s": {"grid": [1.1, 1.4, 1.7, 2.0], "start": 1.4,
                    "sets": lambda v: [f"environment.current_m_s=[{-v}, 0.0, 0.0]"]},
}


def run_point(out: Path, factor: float, what: str, value: float, duration: float, settling: float) -> dict:
    """One mpc run (or its summary from an earlier run): targets met, errors, CP saturation."""
    tag = out / f"{what}_{value:g}_f{factor:g}"
    summary = tag / "summary.json"
    if not summary.is_file():
        sets = [f"vehicle.cp_thrust_scale={factor}", f"vehicle.cp_power_scale={factor}",
                f"mpc.duration_s={duration}", f"mpc.settling_s={settling}"] + SEARCHES[what]["sets"](value)
        cmd = [sys.executable, "-m", "cyclo_ocp.mpc", str(PROBLEM), "--quiet", "--out", str(tag)]
        for s in sets:
            cmd += ["--set", s]
        subprocess.run(cmd, check=False)
    s = json.loads(summary.read_text()) if summary.is_file() else {"status": "not run"}
    return {"factor": factor, "what": what, "value": value, "status": s.get("status"),
            "targets_met": bool(s.get("targets_met")) and s.get("status") == "done",
            "missed": [k for k, v in (s.get("targets") or {}).items() if not v.get("met")],
            "position_error_rms_m": s.get("position_error_rms_m"), "depth_error_rms_m": s.get("depth_error_rms_m"),
            "heading_error_rms_deg": s.get("heading_error_rms_deg"), "energy_Wh": s.get("energy_Wh")}


def search(out: Path, factor: float, what: str, duration: float, settling: float) -> tuple[float | None, list]:
    """Largest grid value held (None: not even the smallest), walking from the start value."""
    grid = SEARCHES[what]["grid"]
    i = grid.index(SEARCHES[what]["start"])
    runs, held = [], None
    first = run_point(out, factor, what, grid[i], duration, settling)
    runs.append(first)
    step = 1 if first["targets_met"] else -1
    if first["targets_met"]:
        held = grid[i]
    while 0 <= i + step < len(grid):
        i += step
        r = run_point(out, factor, what, grid[i], duration, settling)
        runs.append(r)
        if step > 0 and not r["targets_met"]:
            break
        if r["targets_met"]:
            held = grid[i]
            if step < 0:
                break
    return held, runs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--factors", type=float, nargs="+", default=[0.7, 1.0, 1.3])
    ap.add_argument("--what", nargs="+", default=list(SEARCHES), choices=list(SEARCHES))
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--settling", type=float, default=20.0)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "limits.json"
    result = json.loads(path.read_text()) if path.is_file() else {"runs": [], "limits": {}}
    for what in args.what:
        for f in args.factors:
            held, runs = search(args.out, f, what, args.duration, args.settling)
            result["limits"].setdefault(what, {})[f"{f:g}"] = held
            known = {(r["factor"], r["what"], r["value"]) for r in result["runs"]}
            result["runs"] += [r for r in runs if (r["factor"], r["what"], r["value"]) not in known]
            result.update(duration_s=args.duration, settling_s=args.settling)
            path.write_text(json.dumps(result, indent=1))
            print(f"{what} factor {f:g}: largest held {held}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
