"""A sweep run: every point through the cache and an executor, one row per point.

Rows hold the point's identity (``point``, ``role``, ``label``, ``base``, ``name``), its
axis values under their dotted keys, ``key`` (the cache key), ``cached`` (whether this
run took it from the cache), and the figures of :func:`~cyclo_ocp.study.points.run_point`.
Failures are rows with their status; nothing a point does stops the sweep.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from .cache import PointCache, code_version, point_key
from .execute import Progress, run_tasks
from .points import run_point
from .sweep_file import Point

OK_STATUSES = ("optimal", "done")


@dataclass
class SweepRun:
    rows: list
    computed: int
    cached: int
    wall_time_s: float
    code_version: str
    backend: str
    failed: int = 0
    statuses: dict = field(default_factory=dict)


def point_task(p: Point) -> dict:
    data = p.problem.model_dump(mode="json")
    return {"command": p.command, "problem": data, "where": str(p.base_path), "starts": p.starts}


def identity(p: Point) -> dict:
    return {"point": p.index, "role": p.role, "label": p.label, "base": p.base, "name": p.problem.name,
            **{k: v for k, v in p.values.items() if k != "base"}}


def run_sweep(points: list[Point], backend: str = "pool", workers: int | None = None, scheduler: str | None = None,
              client=None, cache_dir: Path | None = None, progress: bool = True, label: str = "") -> SweepRun:
    """Run the points not in the cache (``cache_dir`` None: no cache) and return every row."""
    started = time.perf_counter()
    version = code_version()
    cache = PointCache(cache_dir)
    tasks = [point_task(p) for p in points]
    keys = [point_key(t["command"], t["problem"], t["starts"], version) for t in tasks]
    rows: list = [None] * len(points)
    bar = Progress(len(points), label, enabled=progress)
    todo = []
    for i, k in enumerate(keys):
        hit = cache.get(k)
        if hit is not None:
            rows[i] = {**identity(points[i]), "key": k, "cached": True, **hit}
            bar.step(cached=True, failed=hit.get("status") not in OK_STATUSES)
        else:
            todo.append(i)

    def done(j, row):
        i = todo[j]
        cache.put(keys[i], row)
        rows[i] = {**identity(points[i]), "key": keys[i], "cached": False, **row}
        bar.step(failed=row.get("status") not in OK_STATUSES,
                 note=f"point {points[i].index} {points[i].problem.name}: {row.get('status')}")

    run_tasks([tasks[i] for i in todo], run_point, backend, workers, scheduler, client, done)
    statuses = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    failed = sum(r["status"] not in OK_STATUSES for r in rows)
    return SweepRun(rows, len(todo), len(points) - len(todo), time.perf_counter() - started, version, backend,
                    failed, statuses)
