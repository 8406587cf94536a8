"""``python -m cyclo_ocp.bench``: the project's benchmarks, run on demand (never by the tests).

Speeds are reported as ratios against a baseline measured in the same run (real time,
the adaptive integrator, ...), so the numbers mean the same on any machine.
"""

from __future__ import annotations

import argparse
import json
import sys

from .benchmarks import all_cases


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="cyclo_ocp.bench", description=__doc__.splitlines()[0])
    p.add_argument("cases", nargs="*", help="cases to run (default: all)")
    p.add_argument("--json", action="store_true", help="print JSON only")
    args = p.parse_args(argv)
    CASES = all_cases()
    names = args.cases or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        print(f"cyclo_ocp.bench: unknown case(s) {', '.join(unknown)}; known: {', '.join(CASES)}", file=sys.stderr)
        return 2
    results = []
    for i, n in enumerate(names):
        if not args.json:
            print(f"[{i + 1}/{len(names)}] {n} ...", file=sys.stderr, flush=True)
        r = CASES[n]()
        results.append(r)
        if not args.json:
            print(f"{n}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in r.items()))
    if args.json:
        print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
