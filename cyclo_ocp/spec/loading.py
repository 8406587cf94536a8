"""Reading a problem file: YAML, ``--set`` overrides, and the schema check.

Every failure is a :class:`~cyclo_ocp.spec.errors.ProblemError` that names the file
and the key. A misspelt key is reported as such, with the nearest valid key, and all
of a file's errors are listed at once (up to ten).
"""

from __future__ import annotations

import difflib
import types
import typing
from pathlib import Path

import yaml
from pydantic import BaseModel, ValidationError

from .errors import ProblemError
from .schema import Problem


def read_yaml_mapping(path: Path) -> dict:
    """Read a YAML file that must hold a mapping; every failure is a ``ProblemError``."""
    path = Path(path)
    where = str(path)
    if not path.exists():
        raise ProblemError(where, "", "no such file")
    if not path.is_file():
        raise ProblemError(where, "", "not a regular file")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ProblemError(where, "", f"cannot read: {exc.strerror}") from None
    if b"\x00" in raw:
        raise ProblemError(where, "", "binary file, expected YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ProblemError(where, "", "not UTF-8 text, expected YAML") from None
    if not text.strip():
        raise ProblemError(where, "", "empty file")
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark is not None else ""
        raise ProblemError(where, "", f"not valid YAML{at}") from None
    if not isinstance(data, dict):
        raise ProblemError(where, "", f"expected a mapping at the top level, got {type(data).__name__}")
    return data


def apply_sets(data: dict, sets: list[str]) -> dict:
    """Apply ``--set a.b.c=value`` overrides (value parsed as YAML) to the raw mapping.

    List elements are addressed by index (``controls.schedule.1.rudder_deg=5``); vehicle
    coefficients take one dotted key after ``overrides``. The schema check that follows
    catches unknown keys and wrong types.
    """
    for item in sets:
        if "=" not in item:
            raise ProblemError("--set", item, "expected KEY.PATH=VALUE")
        key, _, text = item.partition("=")
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except yaml.YAMLError:
            raise ProblemError("--set", key, "value is not valid YAML") from None
        parts = key.split(".")
        node = data
        for i, part in enumerate(parts[:-1]):
            nxt = parts[i + 1]
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ProblemError("--set", key, f"no list element '{part}'")
                node = node[int(part)]
                continue
            if not isinstance(node, dict):
                raise ProblemError("--set", key, f"'{part}' is inside a value, not a section")
            if part == "overrides":  # vehicle overrides take one dotted key
                if not isinstance(node.get(part), dict):
                    node[part] = {}
                node = node[part]
                node[".".join(parts[i + 1:])] = value
                break
            if part not in node or node[part] is None:
                node[part] = [] if nxt.isdigit() else {}
            node = node[part]
        else:
            last = parts[-1]
            if isinstance(node, list):
                if not last.isdigit() or int(last) >= len(node):
                    raise ProblemError("--set", key, f"no list element '{last}'")
                node[int(last)] = value
            elif isinstance(node, dict):
                node[last] = value
            else:
                raise ProblemError("--set", key, "the parent is a value, not a section")
    return data


def _model_at(model: type[BaseModel], loc: tuple) -> type[BaseModel] | None:
    """The pydantic model class that holds the last element of ``loc`` (None if not a model)."""
    node: typing.Any = model
    for part in loc[:-1]:
        node = _unwrap(node)
        if isinstance(node, type) and issubclass(node, BaseModel):
            field = node.model_fields.get(str(part))
            if field is None:
                return None
            node = field.annotation
        else:
            args = typing.get_args(node)
            origin = typing.get_origin(node)
            if origin in (list, tuple) and args:
                node = args[0]
            elif origin is dict and len(args) == 2:
                node = args[1]
            else:
                return None
    node = _unwrap(node)
    return node if isinstance(node, type) and issubclass(node, BaseModel) else None


def _unwrap(tp):
    """``X | None`` -> ``X`` (the model inside an optional section)."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        inner = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(inner) == 1:
            return _unwrap(inner[0])
    return tp


def schema_issues(exc: ValidationError, where: str, model: type[BaseModel] = Problem) -> list[tuple[str, str, str]]:
    """Every schema error of a file as ``(where, key, message)``, typos named with a suggestion.

    A misspelt key makes pydantic report both the unknown key and the missing required
    one; the pair is reported once, as the typo with the key it was meant to be.
    """
    errors = exc.errors()
    unknown, missing, other = [], set(), []
    for err in errors:
        loc = tuple(err["loc"])
        if err["type"] == "extra_forbidden":
            unknown.append(loc)
        elif err["type"] == "missing":
            missing.add(loc)
            other.append(err)
        else:
            other.append(err)
    issues, explained = [], set()
    for loc in unknown:
        holder = _model_at(model, loc)
        valid = list(holder.model_fields) if holder is not None else []
        valid = [k for k in valid if not (holder.model_fields[k].exclude)]
        close = difflib.get_close_matches(str(loc[-1]), valid, n=1, cutoff=0.6)
        msg = "unknown key"
        if close:
            msg += f"; did you mean {close[0]}?"
            explained.add(loc[:-1] + (close[0],))
        elif valid:
            msg += f" (valid here: {', '.join(valid)})"
        issues.append((where, ".".join(map(str, loc)), msg))
    for err in other:
        loc = tuple(err["loc"])
        if err["type"] == "missing" and loc in explained:
            continue
        msg = err["msg"]
        if err["type"] == "missing":
            msg = "required key missing"
        issues.append((where, ".".join(map(str, loc)), msg))
    return issues


def validate_problem(data: dict, where: str) -> Problem:
    """Check a raw mapping against the schema; all errors at once as a ``ProblemError``."""
    try:
        return Problem.model_validate(data)
    except ValidationError as exc:
        raise ProblemError.of(schema_issues(exc, where)) from None


def load_problem(path: str | Path, sets: list[str] | None = None) -> Problem:
    """Read, override and validate a problem file (all failures are ``ProblemError``)."""
    path = Path(path)
    data = apply_sets(read_yaml_mapping(path), sets or [])
    return validate_problem(data, str(path))
