"""``python -m cyclo_ocp.linearize PROBLEM.yaml``: trim, linearise, analyse, design an LQR, verify.

Writes summary.json, matrices.npz / matrices.json and PNG plots (poles, step, frequency,
recovery) into --out (default runs/linearize/NAME). Exit 0 done, 1 the computation
failed (no trim, with its residual; an unstable design; no recovery on the nonlinear
model), 2 bad input.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from . import cli
from .jsonable import write_json
from .linear import plots, report
from .linear.lqr import closed_loop_system
from .linear.problem import analyse, fly_recoveries
from .results import OutputDir, base_summary
from .spec.loading import load_problem


def main(args) -> int:
    started = time.perf_counter()
    problem = load_problem(args.problem, args.sets)
    with OutputDir(args.out or cli.default_out("linearize", problem.name), "linearize") as out:
        a = analyse(problem, str(args.problem))
        sections = {"name": problem.name, "vehicle": a.model.name, "trim": report.trim_section(a)}
        if not a.trim.success:
            status = "infeasible"
            message = (f"no setting holds the {problem.linear.condition}: residual {a.trim.residual:.3g} "
                       f"> {problem.linear.trim_tol:g} ({a.trim.message})")
        else:
            sections.update(report.design_section(a))
            runs = fly_recoveries(problem, a)
            sections["recovery"] = report.recovery_section(runs, problem.linear.offset_position_m,
                                                           problem.linear.offset_euler_deg)
            sections["files"] = report.write_matrices(out.tmp, a)
            cl = closed_loop_system(np.asarray(a.sys.A), np.asarray(a.sys.B), a.continuous)
            sections["plots"] = [
                plots.plot_poles(np.linalg.eigvals(np.asarray(a.sys.A)), a.continuous.poles, a.discrete.poles,
                                 a.discrete.sample_time_s, out.tmp),
                plots.plot_steps(cl, a.continuous.states, out.tmp),
                plots.plot_frequency(cl, a.continuous.states, out.tmp),
                plots.plot_recovery(runs, a.model, a.trim.x, out.tmp)]
            ok = sections["stable"] and sections["recovery"]["recovered"]
            status = "done" if ok else "failed"
            message = "" if ok else ("closed loop unstable" if not sections["stable"]
                                     else "the nonlinear closed loop did not recover")
        summary = base_summary("linearize", args.problem, status, started, message)
        summary.update(sections)
        summary["wall_time_s"] = time.perf_counter() - started
        write_json(out.path("summary.json"), summary)
    print(result_line(problem.name, summary, out.target, args.quiet))
    if status != "done":
        print(f"  {message}", file=sys.stderr)
    return cli.EXIT_OK if status == "done" else cli.EXIT_FAILED


def result_line(name: str, summary: dict, target, quiet: bool) -> str:
    """Status and outputs; then the trim power, the ranks and the closed-loop verdict."""
    line = f"{name}: {summary['status']} in {summary['wall_time_s']:.2f} s -> {target}"
    if quiet:
        return line
    tr = summary["trim"]
    parts = [f"trim residual {tr['residual']:.2g}", f"power {tr['total_power_W']:.4g} W"]
    if "bias_power_cost_W" in tr:
        parts.append(f"bias costs {tr['bias_power_cost_W']:.3g} W")
    if "controllability" in summary:
        parts.append(f"controllability rank {summary['controllability']['rank']}/12")
        parts.append("closed loop stable" if summary["stable"] else "closed loop UNSTABLE")
        parts += [f"{r['controller']}: {'recovered' if r['recovered'] else 'NOT recovered'}"
                  for r in summary["recovery"]["runs"]]
    return line + "\n  " + ", ".join(parts)


def entry(argv=None) -> int:
    parser = cli.common_parser("cyclo_ocp.linearize",
                               "Trim, linearise and design an LQR for a problem's linear section.")
    return cli.run(main, parser, argv)


if __name__ == "__main__":
    sys.exit(entry())
