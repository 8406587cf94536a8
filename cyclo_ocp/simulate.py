"""``python -m cyclo_ocp.simulate PROBLEM.yaml``: fly a problem's control schedule.

Writes summary.json, trajectory.csv and PNG plots into --out (default runs/simulate/NAME).
Exit 0 done, 1 the simulation failed (diverged or the integrator gave up), 2 bad input.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import cli
from .jsonable import write_json
from .names import state_key_dict
from .results import OutputDir, base_summary
from .results.trajectory_csv import write_trajectory_csv
from .spec.loading import load_problem


def main(args) -> int:
    started = time.perf_counter()
    problem = load_problem(args.problem, args.sets)
    # the models (CasADi, SciPy) load only once the problem file has passed its checks
    from .sim.envelope import envelope_report
    from .sim.metrics import energy_summary
    from .spec.prepare import edge_controls, simulate_problem

    with OutputDir(args.out or cli.default_out("simulate", problem.name), "simulate") as out:
        res = simulate_problem(problem, str(args.problem))
        prep, tr, figs = res.prepared, res.trajectory, res.figures
        status = "done" if tr.ok else "failed"
        summary = base_summary("simulate", args.problem, status, started, tr.message)
        summary.update({
            "name": problem.name, "vehicle": prep.model.name,
            "integrator": tr.stats.get("integrator"), "duration_s": float(tr.t[-1]) if len(tr.t) else 0.0,
            "trim": None if prep.trim is None else {
                "success": prep.trim.success, "residual": prep.trim.residual,
                "controls": edge_controls(prep.model, prep.trim.u),
                "pitch_deg": float(np.degrees(prep.trim.x[4])), "roll_deg": float(np.degrees(prep.trim.x[3]))},
            "figures": figs,
            "final_state": state_key_dict(tr.x[-1]) if len(tr.t) else {},
            "paper": problem.paper,
        })
        summary.update(energy_summary(tr))
        envelope = envelope_report(prep.model, tr, problem.environment.current_m_s)
        summary["surrogate_envelope_exceeded"] = bool(envelope and envelope["exceeded"])
        summary["surrogate_envelope"] = envelope
        write_trajectory_csv(out.path("trajectory.csv"), tr, prep.model)
        if len(tr.t) > 1:
            from .results.plots import plot_trajectory  # matplotlib only when there is a plot

            summary["plots"] = plot_trajectory(tr, prep.model, out.tmp, problem.name)
        summary["wall_time_s"] = time.perf_counter() - started
        write_json(out.path("summary.json"), summary)
    line = result_line(problem.name, summary, figs, out.target)
    print(line.splitlines()[0] if args.quiet else line)
    if not tr.ok:
        print(f"  {tr.message}", file=sys.stderr)
    cli.warn_envelope("cyclo_ocp.simulate", envelope)
    return cli.EXIT_OK if tr.ok else cli.EXIT_FAILED


def result_line(name: str, summary: dict, figs: dict, target) -> str:
    """Status and outputs; on a second line the manoeuvre's scalar figures with units."""
    parts = [cli.figure_text(k, v) for k, v in figs.items() if isinstance(v, float)]
    if figs.get("steady") is False:
        parts.append(f"NOT STEADY: {figs.get('message')}")
    line = f"{name}: {summary['status']} in {summary['wall_time_s']:.2f} s -> {target}"
    return line + (f"\n  {', '.join(parts)}" if parts else "")


def entry(argv=None) -> int:
    parser = cli.common_parser("cyclo_ocp.simulate", "Fly a problem's control schedule and report the manoeuvre.")
    return cli.run(main, parser, argv)


if __name__ == "__main__":
    sys.exit(entry())
