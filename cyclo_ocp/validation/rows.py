"""The paper's published figures as rows (``data/paper_rows.yaml``), and the replays that give ours.

Each :class:`Row` names a shipped problem and the manoeuvre figure to read from its
simulation. ``basis`` says whether the model value was fitted to that very figure
("fitted": no evidence, shown for completeness) or is a prediction.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Callable

import yaml

from ..spec import load_problem, simulate_problem

DATA = Path(__file__).resolve().parent.parent / "data" / "paper_rows.yaml"
PROBLEMS = Path(__file__).resolve().parents[2] / "problems"


@dataclass(frozen=True)
class Row:
    """One published figure: where it comes from and how to read ours."""

    case: str
    problem: str
    quantity: str
    paper: float
    figure: str              # key in the manoeuvre figures, dotted for nested ones
    magnitude: bool = False  # compare |model| (sign conventions differ, e.g. drift angle)
    basis: str = "prediction"


@lru_cache(maxsize=1)
def _data() -> dict:
    return yaml.safe_load(DATA.read_text())


def fin_rows() -> list[Row]:
    return [Row(**r) for r in _data()["fin_rows"]]


def cp_rows() -> list[Row]:
    return [Row(**r) for r in _data()["cp_rows"]]


def registered_rows() -> list[Row]:
    """Every row the project can fly: the fin-steered replays, then the CP replays."""
    return fin_rows() + cp_rows()


def _figure(figs: dict, dotted: str):
    val = figs
    for part in dotted.split("."):
        val = val.get(part) if isinstance(val, dict) else None
    return val


def evaluate_rows(rows: list[Row], progress: Callable[[str], None] | None = None) -> list[dict]:
    """Fly each row's problem once and compare its figure with the paper's."""
    flown: dict[str, tuple[dict, str]] = {}
    out = []
    for row in rows:
        if row.problem not in flown:
            path = PROBLEMS / f"{row.problem}.yaml"
            res = simulate_problem(load_problem(path), str(path))
            flown[row.problem] = (res.figures, res.trajectory.status)
            if progress is not None:
                progress(f"flew {row.problem}: {res.trajectory.status} ({len(flown)} problems)")
        figs, status = flown[row.problem]
        val = _figure(figs, row.figure)
        if val is not None and row.magnitude:
            val = abs(val)
        rel = None if val is None else (val - row.paper) / abs(row.paper)
        out.append({"case": row.case, "problem": row.problem, "quantity": row.quantity, "paper": row.paper,
                    "model": val, "rel_error": rel, "basis": row.basis, "status": status})
    return out


def fig16_rows(out_dir) -> list[dict]:
    """The Fig. 16 optimum of the reference model (peak efficiency and its advance ratio)."""
    from ..propeller.curves import fig16_curves  # the reference-model sweep takes a while: only on demand

    paper = _data()["fig16_optimum"]
    opt = fig16_curves(out_dir)["optimum"]
    rows = []
    for quantity, model in (("efficiency", opt["eta_max"]), ("lambda", opt["lambda_at_eta_max"])):
        rows.append({"case": paper["case"], "problem": None, "quantity": quantity,
                     "paper": paper[quantity], "model": model, "rel_error": (model - paper[quantity]) / paper[quantity],
                     "basis": "prediction", "status": "done"})
    return rows


def rotor_rows() -> list[dict]:
    """Benedict's two hover rotors: thrust, power and resultant tilt of the reference model.

    The reference model is evaluated at phase 0 (ideal force straight up, -z in rotor
    axes) with no free stream; ``tilt_rotation_deg`` is the angle of the resultant from the
    vertical, positive in the rotor's sense of rotation (-x for omega > 0). The published
    tilts are magnitudes: the sense is argued, not given (docs/propeller_reference.md,
    "Sense of the measured tilt").
    """
    import numpy as np

    from ..propeller.performance import rpm_to_omega, tilt_in_rotation_sense_deg
    from ..propeller.reference import evaluate, load_rotor

    rows = []
    for spec in _data()["rotor_rows"]:
        omega = rpm_to_omega(spec["rpm"])
        res = evaluate(load_rotor(spec["rotor"]), omega, 0.0, (0.0, 0.0))
        fx, fz = res.force
        model = {"thrust_N": float(np.hypot(fx, fz)), "power_W": float(res.power),
                 "tilt_rotation_deg": tilt_in_rotation_sense_deg(res.force, omega)}
        for quantity in ("thrust_N", "power_W", "tilt_rotation_deg"):
            paper, val = spec[quantity], model[quantity]
            rows.append({"case": spec["case"], "problem": None, "quantity": quantity, "paper": paper,
                         "model": val, "rel_error": (val - paper) / abs(paper), "basis": "prediction",
                         "status": "done" if res.converged else "failed"})
    return rows


def markdown_table(rows: list[dict]) -> str:
    lines = ["| case | quantity | paper | model | difference | basis |", "|---|---|---|---|---|---|"]
    for r in rows:
        model = "n/a" if r["model"] is None else f"{r['model']:.3g}"
        diff = "n/a" if r["rel_error"] is None else f"{100 * r['rel_error']:+.0f} %"
        if r["model"] is not None and r["quantity"].endswith("_deg"):
            diff = f"{r['model'] - r['paper']:+.1f} deg"  # an angle's percentage says little (0 is not special)
        lines.append(f"| {r['case']} | {r['quantity']} | {r['paper']:g} | {model} | {diff} | {r['basis']} |")
    return "\n".join(lines) + "\n"
