"""Compiled evaluation of the per-point functions: CasADi C code built with gcc, cached.

The C code comes from CasADi's code generator; the library is built with the system C
compiler (``CC``, default ``cc``), cached on disk under a hash of the generated code and
the flags (so a changed model never reuses a stale library), and loaded with
:func:`casadi.external`. Without a compiler the CasADi virtual machine is kept.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca

JIT_CACHE = Path(os.environ.get("CYCLO_OCP_JIT_CACHE", Path.home() / ".cache" / "cyclo_ocp" / "jit"))
JIT_FLAGS = ("-O1", "-fPIC", "-shared")


def maybe_jit(fn: ca.Function) -> ca.Function:
    """``fn`` compiled to a shared library (cached by a hash of its C code), else ``fn``.

    The C code comes from CasADi's code generator; the library is built with the system C
    compiler (``CC``, default ``cc``) and loaded with :func:`casadi.external`.
    """
    try:
        JIT_CACHE.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
            cg.add(fn)
            cg.generate(tmp + os.sep)
            src = Path(tmp, f"{fn.name()}.c").read_text()
            key = hashlib.sha1((src + " ".join(JIT_FLAGS)).encode()).hexdigest()[:20]
            lib = JIT_CACHE / f"{fn.name()}_{key}.so"
            if not lib.exists():
                c_file = Path(tmp, "src.c")
                c_file.write_text(src)
                tmp_lib = Path(tmp, "lib.so")
                subprocess.run([os.environ.get("CC", "cc"), *JIT_FLAGS, str(c_file), "-o", str(tmp_lib), "-lm"],
                               check=True, capture_output=True, timeout=3600)
                shutil.move(str(tmp_lib), str(lib))
        return ca.external(fn.name(), str(lib))
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:  # no compiler: keep the VM
        warnings.warn(f"JIT compilation of {fn.name()} failed ({exc}); using the CasADi VM")
        return fn


