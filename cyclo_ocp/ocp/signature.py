"""Binding user functions by argument NAME into CasADi SX Functions of a fixed signature.

Every function of an :class:`~cyclo_ocp.ocp.problem.OCP` is given as a Python callable or
a :class:`casadi.Function` that takes any subset of the arguments its kind allows, named
as such:

=========  ====================================  ========================================
kind       allowed argument names                meaning
=========  ====================================  ========================================
point      ``t, x, u, p, tf``                    time (s), state, control, parameters,
                                                 final time (s) at one point of the path
boundary   ``tf, x0, xf, p``                     final time (s), initial and final state,
                                                 parameters
=========  ====================================  ========================================

A Python callable is bound by the names of its parameters (``lambda t, x, u: ...`` gets
the time as ``t``, whatever the order); a parameter with a default value and another
name is left to its default. A ``casadi.Function`` is bound by its input names when they
are all allowed names; a Function with CasADi's default input names (``i0, i1, ...``) is
bound by position in the legacy order (``x, u, p`` on the path, ``tf, xf, p`` for a
Mayer term, ``xf, p`` for a terminal constraint). Anything else is an error that says
which names are allowed.

The returned Function always has the full signature (inputs in the order of the table,
named as there) and one dense column output, whose size is checked against what the
function is for.
"""

from __future__ import annotations

import inspect
import re
from typing import Sequence

import casadi as ca
import numpy as np

POINT_ARGS = ("t", "x", "u", "p", "tf")
BOUNDARY_ARGS = ("tf", "x0", "xf", "p")
ARGS = {"point": POINT_ARGS, "boundary": BOUNDARY_ARGS}

_HINTS = {
    "point": {
        "x0": "the initial state is not an argument along the path (use a boundary constraint)",
        "xf": "the final state is not an argument along the path (use a boundary constraint)",
        "time": "the time is called 't'",
        "state": "the state is called 'x'",
        "control": "the control is called 'u'",
        "params": "the parameters are called 'p'",
        "T": "the final time is called 'tf'",
    },
    "boundary": {
        "x": "'x' is ambiguous at the boundaries: use 'x0' (initial state) or 'xf' (final state)",
        "t": "'t' is ambiguous at the boundaries (t = 0 at the start, tf at the end): use 'tf'",
        "t0": "the initial time is always 0; use 'tf' for the final time",
        "u": "controls are not arguments of boundary functions (add a path constraint instead)",
        "T": "the final time is called 'tf'",
        "params": "the parameters are called 'p'",
    },
}
_DEFAULT_INPUT = re.compile(r"^i\d+$")


class SignatureError(TypeError):
    """A user function whose arguments cannot be bound by name (unknown or ambiguous)."""


def describe(fn) -> str:
    """A short description of a user function for error messages: name and source line."""
    if isinstance(fn, ca.Function):
        return f"casadi.Function {fn.name()!r}"
    name = getattr(fn, "__qualname__", None) or type(fn).__name__
    try:
        src = inspect.getsourcefile(fn)
        line = inspect.getsourcelines(fn)[1]
        return f"{name} ({src}:{line})"
    except (TypeError, OSError):
        return name


def _allowed_text(kind: str) -> str:
    return ", ".join(ARGS[kind])


def bound_names(fn, kind: str, what: str, legacy: Sequence[str] = ()) -> tuple[list[str], dict]:
    """Which allowed arguments ``fn`` takes, and how to pass them.

    Parameters
    ----------
    fn : callable or casadi.Function
    kind : {'point', 'boundary'}
    what : str
        What the function is for (error messages), e.g. ``"dynamics 'f'"``.
    legacy : sequence of str
        Positional order for a casadi.Function with default input names.

    Returns
    -------
    names : list of str
        The allowed names ``fn`` receives, in the order it declares them.
    how : dict
        ``{"positional": [...], "keyword": [...]}`` (Python) or ``{"casadi": True}``.

    Raises
    ------
    SignatureError
        On an unknown, ambiguous or unreadable argument list.
    """
    allowed = ARGS[kind]
    if isinstance(fn, ca.Function):
        names = list(fn.name_in())
        if all(n in allowed for n in names):
            if len(set(names)) != len(names):
                raise SignatureError(f"{what}: {describe(fn)} has repeated input names {names}")
            return names, {"casadi": True}
        if all(_DEFAULT_INPUT.match(n) for n in names) and legacy:
            if len(names) > len(legacy):
                raise SignatureError(f"{what}: {describe(fn)} has {len(names)} unnamed inputs; at most "
                                     f"{len(legacy)} ({', '.join(legacy)}) can be bound by position. Name "
                                     f"its inputs from: {_allowed_text(kind)}")
            return list(legacy[:len(names)]), {"casadi": True}
        bad = [n for n in names if n not in allowed]
        raise SignatureError(f"{what}: {describe(fn)} has inputs named {bad} that are not allowed; "
                             f"name its inputs from: {_allowed_text(kind)}")
    if not callable(fn):
        raise SignatureError(f"{what}: expected a callable or a casadi.Function, got {type(fn).__name__}")
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        raise SignatureError(f"{what}: cannot read the argument names of {describe(fn)}; wrap it in a "
                             f"function whose arguments are named from: {_allowed_text(kind)}") from None
    names, positional, keyword = [], [], []
    for par in sig.parameters.values():
        if par.kind in (par.VAR_POSITIONAL, par.VAR_KEYWORD):
            star = "*" if par.kind == par.VAR_POSITIONAL else "**"
            raise SignatureError(f"{what}: {describe(fn)} takes {star}{par.name}, which is ambiguous (arguments "
                                 f"are bound by name); name each argument from: {_allowed_text(kind)}")
        if par.name in allowed:
            names.append(par.name)
            (positional if par.kind == par.POSITIONAL_ONLY else keyword).append(par.name)
        elif par.default is par.empty:
            hint = _HINTS[kind].get(par.name)
            raise SignatureError(f"{what}: {describe(fn)} has an argument {par.name!r} that cannot be bound"
                                 f"{' (' + hint + ')' if hint else ''}; allowed argument names are: "
                                 f"{_allowed_text(kind)}")
    return names, {"positional": positional, "keyword": keyword}


def _as_column(out, what: str, fn) -> ca.SX:
    """A user function's return value as an SX column (lists, tuples and arrays stacked)."""
    if isinstance(out, (list, tuple)):
        out = ca.vertcat(*[_as_column(o, what, fn) for o in out]) if len(out) else ca.SX(0, 1)
    elif isinstance(out, np.ndarray) and out.dtype == object:
        out = ca.vertcat(*[_as_column(o, what, fn) for o in out.ravel()]) if out.size else ca.SX(0, 1)
    if isinstance(out, ca.MX):
        raise TypeError(f"{what}: {describe(fn)} returned an MX expression; use operations that accept "
                        f"casadi SX symbols (casadi.sin, casadi.vertcat, ...)")
    try:
        out = ca.SX(out)
    except (NotImplementedError, TypeError, RuntimeError):
        raise TypeError(f"{what}: {describe(fn)} returned {type(out).__name__}, which is not a number, "
                        f"a vector or a casadi expression") from None
    if out.size1() > 1 and out.size2() > 1:
        raise ValueError(f"{what}: {describe(fn)} returned a {out.size1()}x{out.size2()} matrix; "
                         f"expected a vector")
    return ca.vec(out)


def bind(fn, kind: str, sizes: dict, what: str, name: str, legacy: Sequence[str] = (),
         n_out: int | None = None, out_desc: str = "") -> ca.Function:
    """``fn`` as an SX Function with the full signature of ``kind``.

    Parameters
    ----------
    fn : callable or casadi.Function
        The user function (see the module docstring).
    kind : {'point', 'boundary'}
    sizes : dict
        Size of every argument of ``kind`` (``{"t": 1, "x": nx, ...}``).
    what : str
        What it is for, in the user's terms (``"dynamics"``, ``"path constraint 'wall'"``).
    name : str
        Name of the returned Function.
    legacy : sequence of str
        Positional order for casadi Functions with default input names.
    n_out : int, optional
        Required number of outputs (None: any).
    out_desc : str
        How that size is called (``"nx"``), for the error message.

    Returns
    -------
    casadi.Function
        ``name(*args of kind) -> out`` (dense column).

    Raises
    ------
    SignatureError
        Unknown or ambiguous argument names.
    ValueError
        Wrong output size or input size, naming the expected shape.
    Exception
        Whatever ``fn`` itself raises, re-raised as itself with a note naming the function.
    """
    names, how = bound_names(fn, kind, what, legacy)
    syms = {a: ca.SX.sym(a, int(sizes[a])) for a in ARGS[kind]}
    if "casadi" in how:
        for i, a in enumerate(names):
            if fn.numel_in(i) != sizes[a]:
                raise ValueError(f"{what}: input {a!r} of {describe(fn)} has {fn.numel_in(i)} elements; "
                                 f"expected shape ({sizes[a]},)")
    try:
        if "casadi" in how:
            out = fn(*[ca.reshape(syms[a], fn.size_in(i)) for i, a in enumerate(names)])
            out = out[0] if isinstance(out, (list, tuple)) else out
        else:
            out = fn(*[syms[a] for a in how["positional"]], **{a: syms[a] for a in how["keyword"]})
    except Exception as exc:  # the user's own error: re-raised as itself, with where it happened
        exc.add_note(f"raised in the {what}: {describe(fn)}, called with CasADi SX symbols "
                     f"({', '.join(f'{a}: ({sizes[a]},)' for a in names)})")
        raise
    col = _as_column(out, what, fn)
    if n_out is not None and col.numel() != n_out:
        desc = f"{out_desc} = {n_out}" if out_desc and out_desc != str(n_out) else str(n_out)
        raise ValueError(f"{what}: {describe(fn)} returned {col.numel()} value(s); expected shape ({desc},)")
    return ca.Function(name, [syms[a] for a in ARGS[kind]], [col], list(ARGS[kind]), ["out"])


def uses(F: ca.Function, arg: str) -> bool:
    """True when the normalised Function ``F`` depends on its input ``arg``."""
    i = F.index_in(arg)
    syms = [ca.SX.sym(F.name_in(k), F.sparsity_in(k)) for k in range(F.n_in())]
    return bool(ca.depends_on(F(*syms), syms[i])) if F.numel_in(i) else False
