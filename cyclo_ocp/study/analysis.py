"""What a study's table says: crossovers between two designs along an axis, Pareto fronts."""

from __future__ import annotations

import math

import numpy as np

OK_STATUSES = ("optimal", "done")


def number_or_none(v):
    """A table cell as a finite float, else None (blank, text, NaN)."""
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def series(rows: list[dict], axis: str, column: str, where: dict | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) of the successful rows matching ``where``, sorted by x (failed rows left out)."""
    pts = []
    for r in rows:
        if r.get("role", "point") != "point" or r.get("status") not in OK_STATUSES:
            continue
        if where and any(r.get(k) != v for k, v in where.items()):
            continue
        x, y = number_or_none(r.get(axis)), number_or_none(r.get(column))
        if x is not None and y is not None:
            pts.append((x, y))
    pts.sort()
    return np.array([p[0] for p in pts]), np.array([p[1] for p in pts])


def crossover(rows: list[dict], axis: str, by: str, column: str) -> dict:
    """Where ``column`` of the two values of ``by`` swap order along ``axis``.

    Compares the two designs at the axis values both solved, takes d = first - second,
    and reports every sign change of d, linearly interpolated between neighbours
    (``crossovers``), which design is lower at each end, and the points compared.
    """
    designs = []
    for r in rows:
        if r.get("role", "point") == "point" and r.get(by) not in designs:
            designs.append(r.get(by))
    out = {"figure": column, "axis": axis, "designs": designs, "crossovers": [], "lower_at_start": None,
           "lower_at_end": None, "compared_at": []}
    if len(designs) != 2:
        out["message"] = f"needs exactly two values of {by}, got {len(designs)}"
        return out
    xa, ya = series(rows, axis, column, {by: designs[0]})
    xb, yb = series(rows, axis, column, {by: designs[1]})
    common = sorted(set(xa.tolist()) & set(xb.tolist()))
    out["only_first"] = sorted(set(xa.tolist()) - set(common))
    out["only_second"] = sorted(set(xb.tolist()) - set(common))
    if not common:
        out["message"] = "no axis value where both solved"
        return out
    a = np.array([ya[xa.tolist().index(x)] for x in common])
    b = np.array([yb[xb.tolist().index(x)] for x in common])
    d = a - b
    out["compared_at"] = [{"x": x, designs[0]: float(p), designs[1]: float(q)} for x, p, q in zip(common, a, b)]
    out["lower_at_start"] = designs[0] if d[0] < 0 else designs[1]
    out["lower_at_end"] = designs[0] if d[-1] < 0 else designs[1]
    for k in range(len(d) - 1):
        if d[k] == 0:
            out["crossovers"].append(float(common[k]))
        elif d[k] * d[k + 1] < 0:
            x0, x1 = common[k], common[k + 1]
            out["crossovers"].append(float(x0 + (x1 - x0) * d[k] / (d[k] - d[k + 1])))
    if d[-1] == 0 and len(d) > 1:
        out["crossovers"].append(float(common[-1]))
    return out


def pareto_front(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (both coordinates minimised), sorted by x."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], points[i][1]))
    front, best_y = [], math.inf
    for i in order:
        if points[i][1] < best_y:
            front.append(i)
            best_y = points[i][1]
    return front


def front_table(rows: list[dict], x: str, y: str, references: list[dict] | None = None) -> dict:
    """The swept points, their non-dominated subset and the references, as plain numbers."""
    pts = []
    for r in rows:
        if r.get("role", "point") != "point" or r.get("status") not in OK_STATUSES:
            continue
        px, py = number_or_none(r.get(x)), number_or_none(r.get(y))
        if px is not None and py is not None:
            pts.append({"point": r.get("point"), "x": px, "y": py})
    idx = pareto_front([(p["x"], p["y"]) for p in pts])
    refs = []
    for ref in references or []:
        r = ref["row"]
        refs.append({"label": ref["label"], "status": r.get("status"), "x": number_or_none(r.get(ref["x"])),
                     "y": number_or_none(r.get(ref["y"])), "x_column": ref["x"], "y_column": ref["y"]})
    # a reference the swept front beats in both coordinates is dominated
    front_pts = [(pts[i]["x"], pts[i]["y"]) for i in idx]
    for ref in refs:
        if ref["x"] is None or ref["y"] is None:
            ref["dominated_by_front"] = None
            continue
        ref["dominated_by_front"] = any(fx <= ref["x"] and fy <= ref["y"] and (fx, fy) != (ref["x"], ref["y"])
                                        for fx, fy in front_pts)
        ref["front_y_at_x"] = _interp_front(front_pts, ref["x"])
    return {"x": x, "y": y, "points": pts, "front": [pts[i] for i in idx], "references": refs}


def _interp_front(front: list[tuple[float, float]], x: float) -> float | None:
    """The front's y at ``x`` (linear between front points; None outside its x range)."""
    if len(front) < 2 or not front[0][0] <= x <= front[-1][0]:
        return front[0][1] if len(front) == 1 and front[0][0] == x else None
    xs, ys = zip(*front)
    return float(np.interp(x, xs, ys))
