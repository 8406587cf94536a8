"""The NMPC's dense QP by DAQP called directly (ctypes), cold or warm-started.

CasADi's ``conic('daqp')`` starts DAQP from an empty working set on every call and
converts its numpy inputs to ``DM`` (about 1 ms per call for the 79 x 79 Hessian and the
86 x 79 rows, twice the solve itself: docs/speed.md, "NMPC step"). :class:`DenseQP` calls
the same DAQP 0.5.0 (the sources vendored for the C library, ``data/cmpc/daqp``) through
``cmpc_qp_solve`` (``data/cmpc/cmpc_qp.c``, shared with the C library) on numpy's memory,
and can start each solve from the previous sample's working set (``warm``): the minimiser
of a strictly convex QP is unique, so a warm start changes the iterations, not the answer
(to DAQP's tolerances).

The library (DAQP and the wrapper, 2-5 s to build on this machine) is compiled once into the JIT cache
with :data:`QP_FLAGS`; without a C compiler :func:`load` returns ``None`` and the
controller keeps CasADi's conic.
"""

from __future__ import annotations

import ctypes
import hashlib
import subprocess
from importlib import resources
from pathlib import Path

import numpy as np

QP_FLAGS = ("-O3",)          # DAQP is small: the optimised build costs seconds (docs/speed.md)
LIBRARY = "libcmpc_qp.so"
SENSE_ACTIVE, SENSE_LOWER = 1, 2
_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int)
_LOADED: dict = {}


def _sources() -> list[Path]:
    data = Path(str(resources.files("cyclo_ocp") / "data" / "cmpc"))
    return sorted((data / "daqp" / "src").glob("*.c")) + [data / "cmpc_qp.c"]


def _include_dirs() -> list[Path]:
    data = Path(str(resources.files("cyclo_ocp") / "data" / "cmpc"))
    return [data, data / "daqp" / "include"]


def _library(flags=QP_FLAGS) -> Path:
    """Where the build of ``flags`` is cached: a hash of the flags and every source and header."""
    from ..ocp.jit import JIT_CACHE

    h = hashlib.sha1(" ".join(flags).encode())
    for p in _sources() + [q for d in _include_dirs() for q in sorted(d.glob("*.h"))]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return JIT_CACHE / f"cmpc_qp_{h.hexdigest()[:20]}.so"


def _build(cc: str, flags, scratch: Path) -> Path | None:
    """DAQP and the wrapper compiled into ``scratch/libcmpc_qp.so`` (None when a step fails)."""
    objs, procs = [], []
    for c_file in _sources():      # all at once: eight small files
        obj = scratch / (c_file.stem + ".o")
        cmd = [cc, *flags, "-fPIC", *[f"-I{d}" for d in _include_dirs()], "-c", str(c_file), "-o", str(obj)]
        procs.append(subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        objs.append(str(obj))
    if any([proc.wait() != 0 for proc in procs]):     # every one waited for
        return None
    out = scratch / LIBRARY
    if subprocess.run([cc, "-shared", *objs, "-o", str(out), "-lm"], capture_output=True).returncode != 0:
        return None
    return out


def load(flags=QP_FLAGS):
    """``cmpc_qp_solve`` typed (one per process), or ``None`` (no compiler, failed build).

    The library is cached, verified and stored like the OCP's (:func:`cyclo_ocp.ocp.jit.load_cached_library`)."""
    from ..ocp.jit import compiler, load_cached_library

    key = tuple(flags)
    if key not in _LOADED:
        cc = compiler()
        fn = None
        if cc is not None:
            lib, _ = load_cached_library(_library(key), lambda scratch: _build(cc, key, scratch), ctypes.CDLL)
            if lib is not None:
                fn = lib.cmpc_qp_solve
                fn.restype = ctypes.c_int
                fn.argtypes = [ctypes.c_int, ctypes.c_int, _D, _D, _D, _D, _D, _I, ctypes.c_int, _D, _I]
        _LOADED[key] = fn
    return _LOADED[key]


class DenseQP:
    """``min 0.5 z'Hz + g'z  s.t. lbx <= z <= ubx, lba <= A z <= uba`` on preallocated memory.

    ``solve`` mirrors what the controller needs of CasADi's conic: (ok, z, status). The
    working set of the last solve is kept in ``sense`` (the rows' order: the ``n`` bounds,
    then the rows of ``A``); ``shift`` moves it for the next sample."""

    def __init__(self, n: int, na: int, fn, warm: bool = False):
        self.n, self.na, self.m = n, na, n + na
        self.fn, self.warm = fn, warm
        self.bl = np.empty(self.m)
        self.bu = np.empty(self.m)
        self.sense = np.zeros(self.m, dtype=np.intc)
        self.x = np.zeros(n)
        self._it = ctypes.c_int(0)
        self.iterations = 0
        self.has_start = False

    def solve(self, H, g, A, lba, uba, lbx, ubx):
        n = self.n
        H = np.ascontiguousarray(H, dtype=float)
        A = np.ascontiguousarray(A, dtype=float)
        g = np.ascontiguousarray(g, dtype=float)
        self.bl[:n], self.bl[n:] = lbx, lba
        self.bu[:n], self.bu[n:] = ubx, uba
        warm = int(self.warm and self.has_start)
        flag = self.fn(n, self.m, _p(H), _p(g), _p(A), _p(self.bl), _p(self.bu),
                       self.sense.ctypes.data_as(_I), warm, _p(self.x), ctypes.byref(self._it))
        self.iterations = self._it.value
        ok = flag == 1 and bool(np.all(np.isfinite(self.x)))
        self.has_start = ok
        if not ok:
            self.sense[:] = 0
        return ok, self.x.copy(), _STATUS.get(flag, str(flag))

    def shift(self, var_perm: np.ndarray, row_perm: np.ndarray) -> None:
        """The next sample's start: the working set moved by one stage (``var_perm`` and
        ``row_perm`` give, for each bound and row, the one whose state it takes)."""
        if self.has_start:
            self.sense[:] = self.sense[np.concatenate([var_perm, self.n + row_perm])]

    def reset(self) -> None:
        self.has_start = False
        self.sense[:] = 0


_STATUS = {1: "EXIT_OPTIMAL", 2: "EXIT_SOFT_OPTIMAL", -1: "EXIT_INFEASIBLE", -2: "EXIT_CYCLE",
           -3: "EXIT_UNBOUNDED", -4: "EXIT_ITERLIMIT", -5: "EXIT_NONCONVEX", -6: "EXIT_OVERDETERMINED_INITIAL"}


def _p(a: np.ndarray):
    return a.ctypes.data_as(_D)
