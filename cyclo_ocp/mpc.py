"""``python -m cyclo_ocp.mpc PROBLEM.yaml``: closed-loop NMPC (or LQR) against a perturbed plant.

``python -m cyclo_ocp.mpc export PROBLEM.yaml [--out DIR] [--build] [--cflags "-O1"]`` writes
the problem's NMPC and EKF as a C library (sources, ``cmpc.h``, Makefile, CMakeLists.txt;
docs/mpc.md, "On board: the C library"), default folder runs/mpc_export/NAME; ``--build``
also compiles it with ``cc`` (``libcmpc.so``) and records the compile time in export.json.

Reads the problem's ``mpc`` section (hold a point or track a solve's optimum, in current,
waves and measurement noise), flies the loop and writes summary.json, trajectory.csv and
plots (plan.png, errors.png, controls.png, solve_times.png) into --out (default
runs/mpc/NAME). Exit 0 the run reached its end, 1 it did not (the plant diverged or the
integrator failed; what was flown is still written, marked failed), 2 bad input.
Targets in the section are checked and reported; a missed target does not change the
exit code (the run itself is done).
"""

from __future__ import annotations

import math
import sys
import time

from . import cli, runtime
from .jsonable import write_json
from .results import OutputDir, base_summary
from .spec.loading import load_problem


class Progress:
    """A one-line progress bar on stderr when it is a terminal, else a line every few seconds; none if quiet."""

    def __init__(self, enabled: bool):
        self.enabled = enabled and sys.stderr.isatty()
        self.last = -1

    def __call__(self, k: int, n: int) -> None:
        if not self.enabled:
            runtime.progress(f"mpc sample {k} of {n}")  # no bar: a line every few seconds (unless --quiet)
            return
        pct = int(100 * k / max(n, 1))
        if pct == self.last and k != n:
            return
        self.last = pct
        bar = "#" * (pct // 4)
        sys.stderr.write(f"\r  mpc [{bar:<25}] {pct:3d}% ({k}/{n} samples)")
        if k == n:
            sys.stderr.write("\n")
        sys.stderr.flush()


def stoppable(integrator):
    """The plant's integrator, stopped by a signal (raised after the step) or by --max-time.

    Over budget it raises the RuntimeError the loop reports as a failed plant step, so the
    loop ends and returns what it flew (written, marked failed).
    """
    def step(**kwargs):
        runtime.check()
        if runtime.over_budget():
            raise RuntimeError(runtime.budget_message())
        with runtime.deferred():
            return integrator(**kwargs)

    return step


def main(args) -> int:
    started = time.perf_counter()
    problem = load_problem(args.problem, args.sets)
    from .nmpc.scenario import check_section

    sec = check_section(problem, str(args.problem))  # bad input before anything is built or written
    from .nmpc import loop, oscillation, output, scenario

    parts = scenario.build_loop(problem, str(args.problem))
    with OutputDir(args.out or cli.default_out("mpc", problem.name), "mpc") as out:
        parts.plant.integrator = stoppable(parts.plant.integrator)
        res = scenario.run_parts(parts, Progress(not args.quiet))
        runtime.check()  # a signal the controller's solver took for an error
        if runtime.budget_hit():
            res.message = f"{runtime.budget_message()} at t = {res.t[-1]:.2f} s" if len(res.t) else runtime.budget_message()
        m = loop.metrics(res, sec.settling_s)
        complete = not res.message and len(res.u) == int(round(sec.duration_s / sec.sample_time_s))
        status = "done" if complete else "failed"
        summary = base_summary("mpc", args.problem, status, started, res.message)
        summary.update({"name": problem.name, "vehicle": parts.vehicle.name, "controller": sec.controller,
                        "mode": sec.mode, "horizon_intervals": sec.horizon_intervals,
                        "sample_time_s": sec.sample_time_s, "settling_s": sec.settling_s, "seed": sec.seed,
                        "preview": sec.preview,
                        "preview_source": sec.preview_source if sec.preview else None,
                        "preview_error": (sec.preview_error.model_dump() if sec.preview and sec.preview_source
                                          == "oracle" and parts.predictor is not None else None),
                        "wave_sensor": (sec.wave_sensor.model_dump()
                                        if sec.preview and sec.preview_source == "sensor" else None),
                        "reference": "track" if sec.track_solution else "hold",
                        "track_solution": sec.track_solution})
        summary.update(m)
        if sec.mode != "converged":   # one SQP step per sample by design: nothing to converge
            summary["sqp_not_converged_steps"] = summary["sqp_converged_fraction"] = None
        summary["duration_s"] = m["duration_s"]
        summary["targets"] = scenario.target_checks(sec, m)
        summary["oscillation"] = oscillation.run_oscillation(res, parts.vehicle, sec.settling_s)
        summary["targets_met"] = scenario.targets_met(summary["targets"], summary["oscillation"])
        summary["saturation"] = output.saturation(res, parts.vehicle, sec.settling_s)
        # the controller predicts with the surrogate: how far the run took it outside its fit
        summary["surrogate_envelope"] = output.envelope(res, parts.vehicle)
        summary["surrogate_envelope_exceeded"] = bool(summary["surrogate_envelope"]
                                                      and summary["surrogate_envelope"]["exceeded"])
        summary["cavitation_margin_min"] = output.cavitation_margin_min(res, parts.vehicle)
        summary["fault"] = ({"cp": sec.fault.cp, "time_s": sec.fault.time_s, "told": sec.fault.told}
                            if sec.fault.cp else None)
        summary.update(fault_detection_summary(res, parts, sec))
        summary["heading"] = sec.heading
        if sec.heading == "free" and len(res.x_ref):   # the weather-optimal heading it ended on
            summary["heading_reference_final_deg"] = float(math.degrees(res.x_ref[-1, 5]))
            summary.update(scenario.heading_summary(parts.reference))
        summary["plant_perturbation"] = {k: v for k, v in parts.plant.factors.items()}
        summary["build_s"] = parts.build_s
        summary.update(parts.info)
        output.write_trajectory(out.path("trajectory.csv"), res, parts.vehicle)
        summary["plots"] = output.plot_run(res, parts.vehicle, out.tmp, problem.name, sec.settling_s)
        summary["wall_time_s"] = time.perf_counter() - started
        write_json(out.path("summary.json"), summary)
    print(result_line(problem.name, summary, out.target, args.quiet))
    if status != "done":
        print(f"  {res.message}", file=sys.stderr)
    cli.warn_envelope("cyclo_ocp.mpc", summary["surrogate_envelope"])
    if summary.get("sqp_not_converged_steps"):
        print(f"cyclo_ocp.mpc: warning: the SQP stopped short of sqp_tol in {summary['sqp_not_converged_steps']} "
              f"of {summary['samples']} steps (max_sqp_iter, or no descent on the merit function)", file=sys.stderr)
    return cli.EXIT_OK if status == "done" else cli.EXIT_FAILED


def fault_detection_summary(res, parts, sec) -> dict:
    """What the CP fault detector found, and the errors after its alarm (None when it is off)."""
    if parts.detector is None:
        return {"fault_detection": False, "fault_detected_s": None, "fault_isolated_cp": None}
    from .nmpc import loop

    out = {"fault_detection": True, "fault_detected_s": res.fault_detected_s,
           "fault_isolated_cp": (parts.vehicle.cps[res.fault_isolated].name
                                 if res.fault_isolated is not None else None),
           # each CP's largest CUSUM statistic against the alarm level: how close a healthy run came
           "fault_statistic_peak": [float(g) for g in parts.detector.g_peak],
           "fault_threshold": float(parts.detector.s.threshold)}
    if res.fault_detected_s is not None and res.fault_detected_s < res.t[-1]:
        m = loop.metrics(res, res.fault_detected_s)
        out["after_detection"] = {k: m[k] for k in ("position_error_rms_m", "position_error_max_m",
                                                    "depth_error_rms_m", "heading_error_rms_deg")}
    return out


def result_line(name: str, s: dict, target, quiet: bool) -> str:
    line = f"{name}: {s['status']} in {s['wall_time_s']:.1f} s -> {target}"
    if quiet:
        return line
    f = cli.fmt
    parts = [f"position RMS {f(s.get('position_error_rms_m'), 'm', 3)} "
             f"(max {f(s.get('position_error_max_m'), 'm', 3)})",
             f"depth RMS {f(s.get('depth_error_rms_m'), 'm', 3)}",
             f"heading RMS {f(s.get('heading_error_rms_deg'), 'deg', 3)}",
             f"roll RMS {f(s.get('roll_rms_deg'), 'deg', 3)} (max {f(s.get('roll_max_deg'), 'deg', 3)})",
             f"pitch RMS {f(s.get('pitch_rms_deg'), 'deg', 3)} (max {f(s.get('pitch_max_deg'), 'deg', 3)})",
             f"energy {f(s.get('energy_Wh'), 'Wh', 3)}",
             f"step median {f(s.get('solve_time_median_ms'), 'ms', 3)} p95 {f(s.get('solve_time_p95_ms'), 'ms', 3)}",
             f"failures {s['solver_failures']}, fallbacks {s['fallbacks']}"]
    osc = s.get("oscillation")
    if osc:
        parts.append(f"OSCILLATION in {osc['signal']}: +-{osc['amplitude']:.3g} {osc['unit']}, "
                     f"period {osc['period_s']:.2g} s ({len(osc['signals'])} signals)")
    if s.get("fault_detection"):
        parts.append(f"fault detected at {s['fault_detected_s']:.2f} s ({s['fault_isolated_cp']})"
                     if s.get("fault_detected_s") is not None else "no fault detected")
    if s["targets"]:
        missed = [k for k, v in s["targets"].items() if not v["met"]] + (["no oscillation"] if osc else [])
        parts.append("targets met" if not missed else f"targets MISSED: {', '.join(missed)}")
    return line + "\n  " + ", ".join(parts)


def export_main(args) -> int:
    """Write (and with ``--build`` compile) the problem's NMPC as a C library."""
    started = time.perf_counter()
    sets = list(args.sets) + ["mpc.backend=python"]
    problem = load_problem(args.problem, sets)
    from .nmpc.scenario import check_section

    sec = check_section(problem, str(args.problem))
    if sec.controller != "nmpc" or sec.mode != "rti" or sec.qp_solver != "daqp":
        from .spec.errors import ProblemError

        key = "controller" if sec.controller != "nmpc" else ("mode" if sec.mode != "rti" else "qp_solver")
        raise ProblemError(str(args.problem), f"mpc.{key}", "the C library is the NMPC's real-time iteration with "
                                                             "DAQP (controller: nmpc, mode: rti, qp_solver: daqp)")
    flags = tuple(args.cflags.split())
    if args.build:
        from .ocp.jit import compiler

        if compiler() is None:
            print("cyclo_ocp.mpc export: --build needs a C compiler (CC or cc on the path)", file=sys.stderr)
            return cli.EXIT_BAD_INPUT
    from .nmpc import export, scenario

    parts = scenario.build_loop(problem, str(args.problem))
    with OutputDir(args.out or cli.default_out("mpc_export", problem.name), "mpc export") as out:
        info = export.write_library(parts.controller, parts.ekf, out.tmp)
        summary = base_summary("mpc export", args.problem, "done", started, "")
        c = parts.controller
        summary.update({"name": problem.name, "vehicle": parts.vehicle.name, "horizon_intervals": c.N,
                        "sample_time_s": c.s.sample_time_s, "controls": list(parts.pm.names),
                        "qp_variables": c.nzv, "qp_rows": c.ncv, "daqp_version": export.DAQP_VERSION,
                        "arena_bytes": export.arena_bytes(c.nzv, c.ncv), "generated_bytes": info["generated_bytes"],
                        "files": info["files"], "build": None})
        if args.build:
            try:
                summary["build"] = export.build(out.tmp, flags)
            except RuntimeError as exc:
                summary.update({"status": "failed", "message": str(exc).splitlines()[0]})
            else:
                summary["build"]["library"] = export.LIBRARY
        summary["wall_time_s"] = time.perf_counter() - started
        write_json(out.path("export.json"), summary)
    line = f"{problem.name}: C library {summary['status']} in {summary['wall_time_s']:.1f} s -> {out.target}"
    if summary["build"]:
        line += f" (built {export.LIBRARY} with {summary['build']['flags']} in {summary['build']['compile_s']:.1f} s)"
    print(line)
    if summary["status"] != "done":
        print(f"  {summary['message']}", file=sys.stderr)
        return cli.EXIT_FAILED
    return cli.EXIT_OK


def entry(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "export":
        parser = cli.common_parser("cyclo_ocp.mpc export", "Write a problem's NMPC and EKF as a C library.")
        parser.add_argument("--build", action="store_true", help="also compile it with cc (libcmpc.so)")
        parser.add_argument("--cflags", default=" ".join(_export_flags()), help="compiler flags of --build")
        return cli.run(export_main, parser, argv[1:])
    parser = cli.common_parser("cyclo_ocp.mpc", "Closed-loop NMPC (or LQR) of a problem's mpc section.")
    return cli.run(main, parser, argv)


def _export_flags():
    from .nmpc.export import EXPORT_FLAGS

    return EXPORT_FLAGS


if __name__ == "__main__":
    sys.exit(entry())
