"""Command line: ``python -m cyclo_ocp.propeller map|fit|curves [--out DIR] [--quiet]``.

map     sweep the reference model over the envelope and write ``cp_map.npz``
        (the shipped ``cyclo_ocp/data/propeller/cp_map.npz`` unless --out DIR);
fit     fit the surrogate to the map (shipped map unless --map PATH) and write
        ``cp_surrogate.json`` (the shipped file unless --out DIR);
curves  write the reference model's Fig. 8 / 9 / 16 curves (PNG + JSON) into
        --out (default ``runs/propeller/``).

Every command writes ``summary.json`` into its output directory (map and fit
default to ``runs/propeller/map`` and ``runs/propeller/fit`` for it) and prints
one summary line.  Exit status: 0 success, 1 failure (a fit that misses its
accuracy bounds is still written, marked ``"status": "failed"``), 2 bad input.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import traceback
from pathlib import Path

from ..results.summary import base_summary

COMMANDS = ("map", "fit", "curves")


class _BadInput(Exception):
    """Bad arguments of this command (exit 2); problem-file errors are ``ProblemError`` elsewhere."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage block
        raise _BadInput(message)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m cyclo_ocp.propeller", add_help=True,
                description="CP reference map, surrogate fit and curves.")
    p.add_argument("command", choices=COMMANDS)
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output directory (map/fit: data products go there instead of the shipped files)")
    p.add_argument("--map", metavar="PATH", default=None, help="fit: map file to fit (default: shipped map)")
    p.add_argument("--quiet", action="store_true", help="no progress output, only the summary line")
    p.add_argument("--allow-stale", action="store_true",
                   help="fit: accept a map built from a different reference-model source")
    p.add_argument("--seed", type=int, default=None, help="map: random seed")
    p.add_argument("--power-form", choices=("energy", "direct"), default="energy",
                   help="fit: P = F.U + L with L >= 0 (energy, written to cp_surrogate_energy.json, the "
                        "default every model uses) or P on its own basis (direct, cp_surrogate.json)")
    from ..cli import add_max_time

    add_max_time(p)
    return p


DEFAULT_OUT = {"map": "runs/propeller/map", "fit": "runs/propeller/fit", "curves": "runs/propeller"}


class _Budget(Exception):
    """--max-time ran out (the run is written, marked failed)."""


def _budget_check() -> None:
    from .. import runtime

    if runtime.over_budget():
        raise _Budget(runtime.budget_message())


def _save_atomic(write, target: Path) -> None:
    """``write(path)`` into a temporary sibling, then moved over ``target``; a signal waits for it."""
    from .. import runtime

    tmp = target.with_name(f".{target.name}.tmp{target.suffix}")
    with runtime.deferred():
        write(tmp)
        os.replace(tmp, target)


def _cmd_map(args, out, log) -> tuple[int, dict, str]:
    from . import map as cpmap
    target = out.path("cp_map.npz") if args.out is not None else cpmap.default_map_path()
    shown = (Path(args.out) / "cp_map.npz") if args.out is not None else target
    last = [0.0]

    def progress(name, i, n):
        _budget_check()
        now = time.perf_counter()
        if now - last[0] > 5 or i == n:
            last[0] = now
            log(f"  map: {name} {i}/{n}")

    kw = {} if args.seed is None else {"seed": args.seed}
    md = cpmap.build_map(progress=progress, **kw)
    _save_atomic(lambda path: cpmap.save_map(md, path), target)
    prov = md["provenance"]
    size = target.stat().st_size
    nc = sum(prov["not_converged"].values())
    info = {"map": str(shown), "size_bytes": size, "n_points": prov["n_reference_evaluations"],
            "not_converged": prov["not_converged"], "peaks": prov["peaks"],
            "build_time_s": prov["build_time_s"],
            "reference_eval_us_per_point": prov["reference_eval_us_per_point"],
            "reference_source_sha256": prov["reference"]["source_sha256"],
            "reference_symmetry_check": prov["reference_symmetry_check"],
            "reference_roughness_check": prov.get("reference_roughness_check")}
    line = (f"map: ok, {prov['n_reference_evaluations']} points ({nc} not converged) in "
            f"{prov['build_time_s']:.1f} s, peak |F| {prov['peaks']['force_N']:.1f} N, "
            f"peak |P| {prov['peaks']['power_W']:.1f} W -> {shown} ({size / 1e6:.2f} MB)")
    return 0, info, line


def _fit_input(args) -> tuple[Path, dict]:
    """The map to fit, checked before anything is written (bad input: exit 2)."""
    from . import map as cpmap
    map_path = Path(args.map) if args.map is not None else cpmap.default_map_path()
    if not map_path.is_file():
        raise _BadInput(f"map file not found: {map_path} (run 'map' first)")
    try:
        md = cpmap.load_map(map_path)
    except Exception as exc:
        raise _BadInput(f"cannot read map {map_path}: {exc}") from None
    return map_path, md


def _cmd_fit(args, out, log) -> tuple[int, dict, str]:
    from . import map as cpmap
    from .fit import fit_map
    from .surrogate import surrogate_path
    map_path, md = _fit_input(args)
    current, _ = cpmap.reference_hash()
    stale = md["provenance"]["reference"]["source_sha256"] != current
    if stale and not args.allow_stale:
        return 1, {"map": str(map_path), "stale_map": True}, \
            f"fit: failed, map {map_path} was built from another reference-model source (run 'map' first)"
    t0 = time.perf_counter()
    surr = fit_map(md, power_form=args.power_form)
    t_fit = time.perf_counter() - t0
    d = surr.data
    d["reference"]["current_source_sha256"] = current
    _budget_check()
    target = out.path("cp_surrogate.json") if args.out is not None else surrogate_path(args.power_form)
    _save_atomic(surr.save, target)
    target = (Path(args.out) / "cp_surrogate.json") if args.out is not None else target
    e = d["errors"]
    h, tr = e["heldout"], e["train"]
    reg = h.get("regions", {})
    info = {"surrogate": str(target), "map": str(map_path), "fit_time_s": t_fit,
            "K_force": d["basis"]["K_force"], "K_power": d["basis"]["K_power"],
            "errors": e, "bounds_pct": d["bounds_pct"], "stale_map": stale,
            "fit_status": d["status"]}
    lossfit = d["fit"].get("loss")
    power_basis = (f"energy form (K_h {lossfit['K_h']}, K_q {lossfit['K_q']})" if lossfit
                   else d["basis"]["K_power"])
    info["energy_checks"] = d.get("energy_checks")
    line = (f"fit: {d['status']}, K force {d['basis']['K_force']} / power {power_basis}, "
            f"held-out force RMS {h['force_rms_pct']:.2f}% worst {h['force_worst_pct']:.2f}%, "
            f"power RMS {h['power_rms_pct']:.2f}% worst {h['power_worst_pct']:.2f}% of peak "
            f"(train force {tr['force_rms_pct']:.2f}/{tr['force_worst_pct']:.2f}%, power "
            f"{tr['power_rms_pct']:.2f}/{tr['power_worst_pct']:.2f}%; held-out relative power RMS "
            f"{h['power_relative_rms_pct']:.1f}%)"
            + (f"; outside the descent cone force {reg['elsewhere']['force_rms_pct']:.2f}/"
               f"{reg['elsewhere']['force_worst_pct']:.2f}%, power {reg['elsewhere']['power_rms_pct']:.2f}/"
               f"{reg['elsewhere']['power_worst_pct']:.2f}%" if "elsewhere" in reg else "")
            + f" -> {target}")
    return (0 if d["status"] == "ok" else 1), info, line


def _cmd_curves(args, out, log) -> tuple[int, dict, str]:
    import matplotlib
    matplotlib.use("Agg")
    from . import curves
    results = {}
    for name in ("fig8_curves", "fig9_curves", "fig16_curves"):
        _budget_check()
        t0 = time.perf_counter()
        res = getattr(curves, name)(out.tmp)
        brief = ({k: v for k, v in res.items() if isinstance(v, (str, int, float, bool)) or v is None}
                 if isinstance(res, dict) else {"result": repr(res)[:200]})
        results[name] = {"scalars": brief, "keys": sorted(res) if isinstance(res, dict) else [],
                         "time_s": time.perf_counter() - t0}
        log(f"  curves: {name} done in {results[name]['time_s']:.1f} s")
    files = sorted(p.name for p in out.tmp.iterdir() if p.suffix in (".png", ".json") and p.name != "summary.json")
    line = f"curves: ok, {len(files)} files -> {out.target}"
    return 0, {"curves": results, "files": files}, line


def main(argv=None) -> int:
    from .. import runtime
    from ..results.output_dir import OutputDir, OutputDirError

    t0 = time.perf_counter()
    try:
        args = _parser().parse_args(argv)
        quiet = args.quiet
        runtime.start("cyclo_ocp.propeller", args.max_time, not quiet)

        def log(msg):
            if not quiet:
                print(msg, file=sys.stderr, flush=True)

        cmd = {"map": _cmd_map, "fit": _cmd_fit, "curves": _cmd_curves}[args.command]
        if args.command == "fit":
            _fit_input(args)  # a missing or unreadable map is bad input: nothing written
        try:
            out = OutputDir(Path(args.out if args.out is not None else DEFAULT_OUT[args.command]),
                            f"propeller {args.command}")
        except OutputDirError as exc:
            raise _BadInput(exc.line()) from None
        with out:
            try:
                rc, info, line = cmd(args, out, log)
                status = "done" if rc == 0 else "failed"
            except (_BadInput, runtime.Interrupted):
                raise
            except Exception as exc:
                runtime.check()  # an interrupt that surfaced as another error
                rc, status = 1, "failed"
                message = f"{type(exc).__name__}: {exc}" if not isinstance(exc, _Budget) else str(exc)
                info = {"error": message, "traceback": None if isinstance(exc, _Budget) else traceback.format_exc()}
                line = f"{args.command}: failed, {message}"
            # the fields every summary starts with (no problem file here: "problem" is null)
            summary = base_summary(args.command, None, status, t0, message=line) | {
                "argv": list(sys.argv[1:] if argv is None else argv), "out_dir": str(out.target)} | info
            from ..jsonable import write_json

            write_json(out.path("summary.json"), summary, indent=1)
        print(line, file=sys.stdout if rc == 0 else sys.stderr)
        return rc
    except _BadInput as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except runtime.Interrupted as exc:
        from ..cli import interrupted

        return interrupted(exc)
    finally:
        runtime.stop()


if __name__ == "__main__":
    sys.exit(main())
