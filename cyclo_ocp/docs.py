"""``python -m cyclo_ocp.docs [--check]``: regenerate docs/problem_files.md from the schema.

With ``--check`` nothing is written; exit 1 when the file differs from the schema.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .spec.schema_doc import render

TARGET = Path(__file__).resolve().parent.parent / "docs" / "problem_files.md"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="cyclo_ocp.docs", description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if stale")
    p.add_argument("--out", type=Path, default=TARGET, help=f"where to write (default {TARGET})")
    args = p.parse_args(argv)
    text = render()
    current = args.out.read_text() if args.out.exists() else ""
    if args.check:
        if current != text:
            print(f"{args.out} is stale: run python -m cyclo_ocp.docs", file=sys.stderr)
            return 1
        print(f"{args.out} is current")
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(text)
    print(f"wrote {args.out} ({len(text.splitlines())} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
