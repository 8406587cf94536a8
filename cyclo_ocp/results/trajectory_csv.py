"""trajectory.csv: time, the 12 states (SI), every control (SI), shaft power per propulsor."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..names import STATES


def trajectory_columns(model, power_names) -> list[str]:
    cols = ["t_s"] + [s.column for s in STATES]
    cols += [f"{c.name}_{c.unit}" for c in model.channels]
    cols += [f"power_{n}_W" for n in power_names] + ["power_total_W"]
    return cols


def write_trajectory_csv(path: Path, tr, model) -> None:
    """time, the 12 states (SI), every control (SI), shaft power per propulsor and total."""
    P = tr.power if tr.power.size else np.zeros((len(tr.t), 0))
    data = np.column_stack([tr.t, tr.x, tr.u, P, P.sum(axis=1)])
    header = ",".join(trajectory_columns(model, tr.power_names))
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")
