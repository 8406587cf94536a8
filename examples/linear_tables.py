"""Modal and controllability tables of both vehicles at rest and at 1.5 m/s.

    python examples/linear_tables.py            # prints the Markdown tables of docs/linear_design.md

Each case is a shipped ``linearize`` problem (with ``--set``-style overrides for the
cases that have no file of their own), trimmed, linearised and analysed by
:func:`cyclo_ocp.linear.problem.analyse`, exactly as ``python -m cyclo_ocp.linearize``
does. The fin-steered vehicle is made neutrally buoyant at rest: with its 13.6 kg of net
buoyancy and no speed, no setting of planes and screw holds it (its trim is infeasible,
which ``linearize`` reports as such).
"""

from __future__ import annotations

from pathlib import Path

from cyclo_ocp.linear.problem import analyse
from cyclo_ocp.spec.loading import load_problem

ROOT = Path(__file__).resolve().parent.parent
CASES = [
    ("explorer_cp at rest (80 rpm bias)", "hover_lqr.yaml", []),
    ("explorer_cp at 1.5 m/s", "cruise_lqr.yaml", []),
    ("explorer_sp at rest (neutral)", "cruise_lqr_sp.yaml",
     ["vehicle.neutral_buoyancy=true", "linear.condition=hover", "linear.speed_m_s=0.0"]),
    ("explorer_sp at 1.5 m/s", "cruise_lqr_sp.yaml", []),
]
# the states a station-keeping or tracking controller cares about most
KEY_STATES = ["y_m", "z_m", "psi_rad", "u_m_s", "v_m_s", "w_m_s", "r_rad_s"]


def _fmt(v: float) -> str:
    return f"{v:.2f}" if v >= 0.005 else ("0" if v < 1e-6 else f"{v:.0e}")


def analyse_cases():
    out = []
    for label, file, sets in CASES:
        problem = load_problem(ROOT / "problems" / file, sets)
        out.append((label, analyse(problem, file)))
    return out


def mode_table(label: str, a) -> list[str]:
    rows = [f"**{label}** (trim power {a.trim.total_power_w:.0f} W)", "",
            "| eigenvalue (1/s) | natural frequency (rad/s) | damping | dominant states | reached by |",
            "|---|---|---|---|---|"]
    for m in a.modes:
        lam = m.eigenvalue  # one of each complex pair
        text = f"{lam.real:.3g}" + (f" ± {abs(lam.imag):.3g}j" if abs(lam.imag) > 1e-12 else "")
        damp = "-" if m.damping != m.damping else f"{m.damping:.2f}"
        reach = ", ".join(g for g, c in m.input_coupling.items() if c > 1e-3) or "none"
        rows.append(f"| {text} | {m.natural_frequency_rad_s:.3g} | {damp} | {', '.join(m.dominant_states)} "
                    f"| {reach} |")
    return rows


def controllability_table(cases) -> list[str]:
    head = "| case | rank | " + " | ".join(KEY_STATES) + " |"
    rows = [head, "|" + "---|" * (len(KEY_STATES) + 2)]
    for label, a in cases:
        c = a.controllability
        rows.append(f"| {label} | {c.rank}/12 | " + " | ".join(_fmt(c.fraction[k]) for k in KEY_STATES) + " |")
        for group, frac in a.reach_by_group.items():
            rows.append(f"| &nbsp;&nbsp;{group} alone | | " + " | ".join(_fmt(frac[k]) for k in KEY_STATES) + " |")
    return rows


def main() -> None:
    cases = analyse_cases()
    print("Controllability: the fraction of each state's direction that the actuators reach in 20 s "
          "(Gramian, Bryson-scaled; 1 = fully; the rank counts Gramian directions above 1 % of a Bryson unit)\n")
    print("\n".join(controllability_table(cases)))
    print()
    for label, a in cases:
        print("\n".join(mode_table(label, a)))
        print()


if __name__ == "__main__":
    main()
