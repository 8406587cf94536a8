"""The rows of a study as one table: CSV always, Parquet when pyarrow is importable."""

from __future__ import annotations

import csv
import math
from pathlib import Path

LEAD = ("point", "role", "label", "base", "name")
AFTER = ("status", "message", "cached", "key")


def columns(rows: list[dict], axis_keys: list[str]) -> list[str]:
    """Identity first, then the axis keys, status, and every other column sorted."""
    seen = []
    for r in rows:
        for k in r:
            if k not in seen:
                seen.append(k)
    head = [k for k in (*LEAD, *axis_keys, *AFTER) if k in seen]
    skip = {"traceback"}
    return head + sorted(k for k in seen if k not in head and k not in skip)


def _cell(v):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return ""
    return v


def write_csv(path: Path, rows: list[dict], cols: list[str]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r.get(c)) for c in cols])


def parquet_available() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def write_parquet(path: Path, rows: list[dict], cols: list[str]) -> bool:
    """Write the table as Parquet; False (nothing written) when pyarrow is not installed."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return False
    data = {}
    for c in cols:
        vals = [r.get(c) for r in rows]
        kinds = {type(v) for v in vals if v is not None}
        if kinds <= {int, float} and kinds:
            vals = [None if v is None else float(v) for v in vals] if float in kinds else vals
        elif len(kinds) > 1:  # mixed column: as text
            vals = [None if v is None else str(v) for v in vals]
        data[c] = vals
    pq.write_table(pa.table(data), path)
    return True


def read_csv(path: Path) -> list[dict]:
    """The CSV back as rows of text (for tests and quick looks)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
