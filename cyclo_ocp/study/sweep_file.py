"""The sweep-file schema and the points it stands for.

A sweep file (YAML) names a base problem and axes over problem keys, with the same
dotted paths as ``--set`` (``initial.velocity_m_s.0``, ``ocp.control_bounds.cp1_rpm.1``)::

    name: uturn_speed
    base: ../uturn.yaml            # relative to this file
    command: solve                 # or simulate
    sets: [ocp.mesh.intervals=30]  # applied to every point
    mode: grid                     # grid (every combination), zip (side by side), random
    axes:
      - key: base                  # the base problem itself can be an axis
        values: [../uturn.yaml, {problem: ../uturn_sp.yaml, sets: [ocp.mesh.intervals=40]}]
      - key: initial.velocity_m_s.0
        values: [0.1, 0.5, 1.0]
        also: [ocp.terminal.u_m_s.value]   # keys that take the same value
        paired: {ocp.final_time_guess_s: [200, 60, 30]}   # keys with a value of their own per point
      - key: ocp.final_time_s
        grid: {start: 20.0, stop: 40.0, num: 5}
    # random mode: axes with random: {low: .., high: ..}, and samples: {n: 20, seed: 0}

Unknown keys and bad values are :class:`~cyclo_ocp.spec.errors.ProblemError` naming the
sweep-file key; so is a point whose problem does not pass the problem schema (named by
the axis that set the offending key). A base given as ``{problem: FILE, sets: [...]}``
has overrides of its own, applied after the axes' (so a base can keep a key fixed
that an axis varies for the others); ``--set`` on the command line comes last.
"""

from __future__ import annotations

import copy
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..spec.errors import ProblemError
from ..spec.loading import apply_sets, read_yaml_mapping, schema_issues, validate_problem
from ..spec.schema import Problem

BASE_KEY = "base"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GridRange(_Strict):
    start: float = Field(description="first value")
    stop: float = Field(description="last value (included)")
    num: int = Field(ge=1, le=10000, description="number of evenly spaced values")
    log: bool = Field(False, description="space the values geometrically (start, stop > 0)")


class RandomRange(_Strict):
    low: float = Field(description="lower end of the uniform draw")
    high: float = Field(description="upper end of the uniform draw")
    log: bool = Field(False, description="draw uniformly in log space (low, high > 0)")

    @model_validator(mode="after")
    def _ordered(self):
        if not self.low < self.high:
            raise ValueError("need low < high")
        if self.log and self.low <= 0:
            raise ValueError("log draws need low > 0")
        return self


class BaseChoice(_Strict):
    """One value of the ``base`` axis given with overrides of its own."""

    problem: str = Field(min_length=1, description="problem file, relative to the sweep file")
    sets: list[str] = Field(default_factory=list, description="--set overrides for this base only")


class Axis(_Strict):
    key: str = Field(min_length=1, description="problem key as for --set (or 'base': the base problem file)")
    values: list | None = Field(None, description="the values, as listed")
    grid: GridRange | None = Field(None, description="evenly spaced values")
    random: RandomRange | None = Field(None, description="seeded uniform draws (mode: random)")
    also: list[str] = Field(default_factory=list, description="further problem keys set to the same value")
    paired: dict[str, list] = Field(default_factory=dict,
        description="further problem keys with a list of their own, one value per value of this axis "
                    "(values or grid axes)")

    @model_validator(mode="after")
    def _one_source(self):
        given = [n for n in ("values", "grid", "random") if getattr(self, n) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of values, grid, random (got {', '.join(given) or 'none'})")
        if self.values is not None and not self.values:
            raise ValueError("values is empty")
        if self.paired:
            if self.random is not None:
                raise ValueError("paired needs a values or grid axis")
            n = len(self.listed())
            bad = [k for k, v in self.paired.items() if len(v) != n]
            if bad:
                raise ValueError(f"paired lists need {n} values, one per value of the axis: {', '.join(bad)}")
        if self.key == BASE_KEY:
            if self.values is None or self.also or self.paired:
                raise ValueError("the base axis takes a list of problem files under values, and no also")
            self.values = [BaseChoice.model_validate(v) if isinstance(v, dict) else v for v in self.values]
            if not all(isinstance(v, (str, BaseChoice)) for v in self.values):
                raise ValueError("base values are problem files, or {problem: FILE, sets: [...]}")
        return self

    def listed(self) -> list:
        if self.values is not None:
            return list(self.values)
        g = self.grid
        if g is not None:
            vals = np.geomspace(g.start, g.stop, g.num) if g.log else np.linspace(g.start, g.stop, g.num)
            return [float(v) for v in vals]
        raise ValueError("a random axis has no listed values")


class Samples(_Strict):
    n: int = Field(ge=1, le=100000, description="number of random points")
    seed: int = Field(0, description="seed of the draws (the same seed gives the same points)")


class Reference(_Strict):
    """A run drawn beside a Pareto front (a hand-picked setting replayed, an optimum)."""

    label: str = Field(min_length=1, description="legend text")
    problem: str = Field(min_length=1, description="problem file, relative to the sweep file")
    command: Literal["solve", "simulate"] = Field("solve", description="how the reference is run")
    sets: list[str] = Field(default_factory=list, description="--set overrides of the reference problem")
    x: str | None = Field(None, description="column giving its x (default: the front's x)")
    y: str | None = Field(None, description="column giving its y (default: the front's y)")


class Pareto(_Strict):
    x: str = Field("final_time_s", description="column on the x axis (minimised)")
    y: str = Field("energy_Wh", description="column on the y axis (minimised)")
    references: list[Reference] = Field(default_factory=list, description="runs drawn beside the front")


class Compare(_Strict):
    """Two bases compared along a numeric axis: the crossover of each figure."""

    axis: str = Field(description="the numeric axis (its key) along which they are compared")
    by: str = Field(BASE_KEY, description="the axis (key) with the two things compared")
    figures: list[str] = Field(min_length=1, description="table columns compared (lower is better)")


class SweepFile(_Strict):
    name: str = Field(min_length=1, description="name of the study (default output runs/sweep/<name>)")
    description: str = Field("", description="free text")
    base: str = Field(min_length=1, description="base problem file, relative to the sweep file")
    command: Literal["solve", "simulate"] = Field("solve", description="what each point runs")
    sets: list[str] = Field(default_factory=list, description="--set overrides applied to every point")
    mode: Literal["grid", "zip", "random"] = Field("grid",
        description="grid: every combination; zip: the i-th values together; random: seeded draws")
    axes: list[Axis] = Field(min_length=1, description="what varies")
    samples: Samples | None = Field(None, description="random mode: how many points, and the seed")
    starts: int = Field(1, ge=1, le=64, description="multi-start solves per point (solve only)")
    plots: list[str] | None = Field(None, description="columns plotted against the axes (default: the headline "
                                                      "figures)")
    pareto: Pareto | None = Field(None, description="draw the points as a front (and references beside it)")
    compare: Compare | None = Field(None, description="crossover of each figure between two bases")

    @model_validator(mode="after")
    def _consistent(self):
        keys = [a.key for a in self.axes]
        if len(set(keys)) != len(keys):
            raise ValueError("two axes have the same key")
        random_axes = [a.random is not None for a in self.axes]
        if self.mode == "random":
            if self.samples is None:
                raise ValueError("mode random needs samples: {n: .., seed: ..}")
        elif any(random_axes):
            raise ValueError("random ranges need mode: random")
        if self.mode == "zip":
            lengths = {len(a.listed()) for a in self.axes}
            if len(lengths) > 1:
                raise ValueError(f"zip needs axes of one length (got {sorted(lengths)})")
        if self.compare is not None:
            for k in (self.compare.axis, self.compare.by):
                if k not in keys:
                    raise ValueError(f"compare names '{k}', which is not an axis")
        return self


@dataclass
class Point:
    """One point of a sweep: its axis values and its resolved problem."""

    index: int
    values: dict           # axis key -> value (as the sweep file gives it)
    base: str              # problem file as written in the sweep file
    base_path: Path        # and resolved
    sets: list             # every --set the point applies (sweep sets first, then the axes)
    problem: Problem
    command: str
    starts: int = 1
    role: str = "point"    # point, or reference
    label: str = ""


def load_sweep(path, extra_sets: list[str] | None = None) -> tuple[SweepFile, list[Point]]:
    """Read and check a sweep file and resolve every point (all failures are ``ProblemError``)."""
    path = Path(path)
    where = str(path)
    data = read_yaml_mapping(path)
    try:
        sweep = SweepFile.model_validate(data)
    except ValidationError as exc:
        raise ProblemError.of(schema_issues(exc, where, SweepFile)) from None
    points = resolve_points(sweep, path, list(extra_sets or []))
    return sweep, points


def axis_values(sweep: SweepFile) -> list[dict]:
    """Every point's axis values, in order."""
    axes = sweep.axes
    if sweep.mode == "grid":
        combos = itertools.product(*[a.listed() for a in axes])
        return [dict(zip([a.key for a in axes], c)) for c in combos]
    if sweep.mode == "zip":
        return [dict(zip([a.key for a in axes], c)) for c in zip(*[a.listed() for a in axes])]
    rng = np.random.default_rng(sweep.samples.seed)
    out = []
    for _ in range(sweep.samples.n):
        vals = {}
        for a in axes:
            if a.random is not None:
                r = a.random
                v = np.exp(rng.uniform(np.log(r.low), np.log(r.high))) if r.log else rng.uniform(r.low, r.high)
                vals[a.key] = float(v)
            else:
                listed = a.listed()
                vals[a.key] = listed[int(rng.integers(len(listed)))]
        out.append(vals)
    return out


def _set_text(key: str, value) -> str:
    return f"{key}={json.dumps(value)}"


def _relative(sweep_path: Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else (sweep_path.parent / p)


def resolve_points(sweep: SweepFile, path: Path, extra_sets: list[str]) -> list[Point]:
    where = str(path)
    issues: list[tuple[str, str, str]] = []
    raw_cache: dict[str, dict] = {}

    def base_raw(name: str, key: str) -> dict | None:
        if name not in raw_cache:
            try:
                raw_cache[name] = read_yaml_mapping(_relative(path, name))
            except ProblemError as exc:
                issues.extend((where, key, f"{name}: {m}") for _, _, m in exc.issues)
                raw_cache[name] = None
        return raw_cache[name]

    axis_of = {}
    for i, a in enumerate(sweep.axes):
        for k in [a.key, *a.also, *a.paired]:
            axis_of[k] = i
    points = []
    for idx, vals in enumerate(axis_values(sweep)):
        base = vals.get(BASE_KEY, sweep.base)
        base_sets = []
        if isinstance(base, BaseChoice):
            base, base_sets = base.problem, list(base.sets)
            vals = {**vals, BASE_KEY: base}
        raw = base_raw(base, f"axes.{axis_of[BASE_KEY]}.values" if BASE_KEY in vals else "base")
        if raw is None:
            continue
        sets = list(sweep.sets)
        for i, a in enumerate(sweep.axes):
            if a.key == BASE_KEY:
                continue
            sets += [_set_text(k, vals[a.key]) for k in [a.key, *a.also]]
            if a.paired:
                j = a.listed().index(vals[a.key])
                sets += [_set_text(k, v[j]) for k, v in a.paired.items()]
        sets += base_sets + list(extra_sets)  # a base's own sets, then the command line's, have the last word
        problem = _point_problem(raw, sets, where, sweep, axis_of, base, issues)
        if problem is None:
            continue
        if sweep.command == "solve" and problem.ocp is None:
            issues.append((where, "command", f"{base}: solve needs an ocp section"))
            continue
        if sweep.command == "simulate" and problem.simulation is None:
            issues.append((where, "command", f"{base}: simulate needs a simulation section"))
            continue
        starts = sweep.starts if sweep.starts > 1 else (problem.ocp.starts if problem.ocp is not None else 1)
        points.append(Point(idx, vals, base, _relative(path, base), sets, problem, sweep.command,
                            starts if sweep.command == "solve" else 1))
    if sweep.pareto is not None:
        for j, ref in enumerate(sweep.pareto.references):
            key = f"pareto.references.{j}"
            raw = base_raw(ref.problem, f"{key}.problem")
            if raw is None:
                continue
            problem = _point_problem(raw, list(ref.sets), where, sweep, {}, ref.problem, issues, key)
            if problem is None:
                continue
            if ref.command == "solve" and problem.ocp is None:
                issues.append((where, f"{key}.command", f"{ref.problem}: solve needs an ocp section"))
                continue
            points.append(Point(len(points), {}, ref.problem, _relative(path, ref.problem), list(ref.sets), problem,
                                ref.command, 1, "reference", ref.label))
    if issues:
        seen, unique = set(), []
        for it in issues:
            if it not in seen:
                seen.add(it)
                unique.append(it)
        raise ProblemError.of(unique)
    return points


def _point_problem(raw, sets, where, sweep, axis_of, base, issues, sets_key="sets") -> Problem | None:
    """A point's problem, or None with its issues named by the sweep-file key responsible."""
    data = copy.deepcopy(raw)
    try:
        data = apply_sets(data, sets)
        return validate_problem(data, base)
    except ProblemError as exc:
        for _, key, msg in exc.issues:
            issues.append(_blame(where, key, msg, axis_of, sets_key, base))
        return None


def _blame(where, key, msg, axis_of, sets_key, base):
    """Name the sweep-file key behind a problem-schema issue at ``key`` (dotted problem key)."""
    for akey, i in axis_of.items():
        if key == akey or key.startswith(akey + ".") or akey.startswith(key + "."):
            return where, f"axes.{i}.key", f"{akey}: {msg}"
    return where, sets_key, f"{base}: {key}: {msg}" if key else f"{base}: {msg}"
