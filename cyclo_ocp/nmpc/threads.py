"""One BLAS thread for the controller: the condensed QP's matrices (a few hundred rows) are
too small to gain from threads, and on a shared machine OpenBLAS's spinning threads made
every step 2-3x slower (measured on station keeping: preparation 35 -> 8 ms median, QP
59 -> 27 ms with one thread; docs/mpc.md). Sets the thread count of every OpenBLAS the
process has loaded (numpy's and scipy's), through its own C entry point; does nothing where
there is none. The environment variable OPENBLAS_NUM_THREADS, when set, wins.
"""

from __future__ import annotations

import ctypes
import os

_NAMES = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads", "openblas_set_num_threads64_",
          "openblas_set_num_threads")


def limit_blas_threads(n: int = 1) -> int:
    """Set the loaded OpenBLAS libraries to ``n`` threads; returns how many were set."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return 0
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and line.split()[-1].startswith("/")}
    except OSError:
        return 0
    done = 0
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _NAMES:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(ctypes.c_int(n))
                done += 1
                break
    return done
