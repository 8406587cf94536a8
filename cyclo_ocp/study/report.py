"""Writing a finished sweep: the table, the plots, the crossovers and the Pareto front."""

from __future__ import annotations

from pathlib import Path

from ..jsonable import write_json
from .analysis import crossover, front_table
from .plots import HEADLINE, plot_crossover, plot_figures, plot_front
from .run import SweepRun
from .sweep_file import SweepFile
from .table import columns, write_csv, write_parquet


def write_study(sweep: SweepFile, points: list, run: SweepRun, out_dir: Path) -> dict:
    """Write points.csv (+ .parquet), plots, compare.json / pareto.json; return the summary fields."""
    out_dir = Path(out_dir)
    rows = run.rows
    axis_keys = [a.key for a in sweep.axes]
    cols = columns(rows, axis_keys)
    write_csv(out_dir / "points.csv", rows, cols)
    tables = ["points.csv"]
    if write_parquet(out_dir / "points.parquet", rows, cols):
        tables.append("points.parquet")
    figures = sweep.plots or [c for c in HEADLINE if c in cols]
    plots = plot_figures(rows, axis_keys, figures, out_dir)
    summary = {
        "name": sweep.name, "description": sweep.description, "sweep_command": sweep.command,
        "points": len(rows), "computed": run.computed, "cached": run.cached, "failed": run.failed,
        "statuses": run.statuses, "backend": run.backend, "code_version": run.code_version,
        "compute_wall_time_s": run.wall_time_s,
        "point_wall_time_s": sum(float(r.get("wall_time_s") or 0.0) for r in rows if not r.get("cached")),
        "tables": tables, "columns": cols, "plots": plots,
    }
    if sweep.compare is not None:
        c = sweep.compare
        results = [crossover(rows, c.axis, c.by, f) for f in c.figures]
        names = {p.base: p.problem.name for p in points}
        summary["compare"] = {"axis": c.axis, "by": c.by, "figures": results, "names": names}
        write_json(out_dir / "compare.json", summary["compare"])
        plots.append(plot_crossover(rows, results, names, out_dir / "crossover.png", sweep.name))
    if sweep.pareto is not None:
        pa = sweep.pareto
        ref_rows = [r for p, r in zip(points, rows) if p.role == "reference"]
        refs = [{"label": spec.label, "row": r, "x": spec.x or pa.x, "y": spec.y or pa.y}
                for spec, r in zip(pa.references, ref_rows)]
        front = front_table(rows, pa.x, pa.y, refs)
        summary["pareto"] = front
        write_json(out_dir / "pareto.json", front)
        plots.append(plot_front(front, out_dir / "pareto.png", sweep.name))
    return summary
