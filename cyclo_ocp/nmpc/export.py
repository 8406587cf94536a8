"""The NMPC and its EKF as a self-contained C library (``python -m cyclo_ocp.mpc export``).

:func:`write_library` writes into a folder:

* ``cmpc_gen_*.c`` / ``.h``: CasADi's generated code of :mod:`cyclo_ocp.nmpc.rti`'s
  Functions (the RTI step with the stage sensitivities, the condensing and the DAQP call;
  the plan's shift; the EKF's prediction and update), one file per function so that they
  compile in parallel;
* ``cmpc.c`` / ``cmpc.h``: the step API (documented in the header), ``cmpc_config.h``:
  the dimensions, control names and limits of this problem; ``cmpc_qp.c`` / ``.h``: the
  QP by DAQP, warm-started from the last sample's working set with ``mpc.qp_warm_start``;
* ``daqp/``: DAQP 0.5.0 (MIT licence, the version CasADi's DAQP interface is built
  against), whose ``malloc``/``free`` are routed to a fixed arena (``cmpc_alloc.h``) sized
  here, so nothing allocates after ``cmpc_init``;
* ``Makefile`` and ``CMakeLists.txt``.

:func:`build` compiles it with the system C compiler (``CC``, default ``cc``) into
``libcmpc.so``; :func:`cached_library` does both under a hash of the sources in the JIT
cache, for the ``c`` backend.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from importlib import resources
from pathlib import Path

import casadi as ca

from ..names import NX
from . import rti

TEMPLATES = ("cmpc.c", "cmpc.h", "cmpc_alloc.h", "cmpc_qp.c", "cmpc_qp.h", "example.c", "Makefile", "CMakeLists.txt")
DAQP_VERSION = "0.5.0"
LIBRARY = "libcmpc.so"
# measured for explorer_cp on the 2-core machine under load: -O1 173 s to build, -O2 269 s
# (417 s at a higher load) and its step no faster in the same loop (docs/mpc.md, "On board")
EXPORT_FLAGS = ("-O1",)
# the QP solver (DAQP and cmpc_qp.c, about 2 s to build) is compiled optimised whatever the
# generated code's flags: its setup (the Hessian's factor, A R^-1) is a third of the step
QP_EXTRA_FLAGS = ("-O3",)


def _data_dir() -> Path:
    return Path(str(resources.files("cyclo_ocp") / "data" / "cmpc"))


def functions(nmpc, ekf) -> dict:
    """The four generated functions, by the name the C wrapper calls."""
    return {"cg_rti": rti.rti_function(nmpc, "cg_rti"),
            "cg_shift": rti.shift_function(nmpc, "cg_shift"),
            "cg_ekf_predict": rti.ekf_predict_function(ekf, "cg_ekf_predict"),
            "cg_ekf_update": rti.ekf_update_function(ekf, "cg_ekf_update")}


def arena_bytes(nz: int, nc: int) -> int:
    """A bound on what DAQP 0.5.0 allocates for one dense QP (n = nz, m = nz + nc, ms = nz):
    its LDP (M, Rinv, bounds, scalings: ``setup_daqp_ldp``) and workspace
    (``allocate_daqp_workspace``), with 16-byte alignment per block and a margin."""
    n, m = nz, nz + nc
    doubles = n * (m - n) + (n + 1) * n // 2 + n + 9 * m + 6 * (n + 1) + (n + 1) * (n + 2) // 2 + 2 * n
    ints = m + (n + 1) + m
    return int(8 * doubles + 4 * ints + 64 * 16 + 65536)


def _c_array(values, fmt="{:.17g}") -> str:
    vals = [fmt.format(float(v)) if fmt else str(int(v)) for v in values]
    return "{" + ", ".join(vals or ["0"]) + "}"


def config_header(nmpc, ekf) -> str:
    """``cmpc_config.h``: dimensions, names and the limits at export."""
    from .controller import FAULT_BOX_RAD_S, SPIN_UP_RAD_S

    pm = nmpc.m
    slots = [i for pair in pm.cp_slots for i in pair]
    names = ", ".join(f'"{n}"' for n in pm.names)
    lines = [
        "/* Written by cyclo_ocp (mpc export): this problem's dimensions and limits. SI units. */",
        "#ifndef CMPC_CONFIG_H", "#define CMPC_CONFIG_H",
        f"#define CMPC_NX {NX}            /* states */",
        f"#define CMPC_NU {nmpc.nu}            /* controls (Cartesian CP pairs) */",
        f"#define CMPC_N {nmpc.N}             /* horizon intervals */",
        f"#define CMPC_NP {pm.np_}            /* stage parameters: fluid velocity (3), acceleration (3), CP health */",
        f"#define CMPC_NCP {pm.n_cp}            /* cycloidal propellers */",
        f"#define CMPC_NZ {NX + 3}            /* EKF state: x and the current */",
        f"#define CMPC_DT {nmpc.s.sample_time_s!r}        /* sample time (s) */",
        f"#define CMPC_QP_VARIABLES {nmpc.nzv}",
        f"#define CMPC_QP_ROWS {nmpc.ncv}",
        f"#define CMPC_ARENA_BYTES {arena_bytes(nmpc.nzv, nmpc.ncv)}u",
        f"#define CMPC_SPIN_UP {SPIN_UP_RAD_S!r}   /* rad/s: plan guess of a stopped CP */",
        f"#define CMPC_FAULT_BOX {FAULT_BOX_RAD_S!r}  /* rad/s: box of a CP known to be stuck */",
        "#define CMPC_EKF_P0_STATE 1e-2",
        f"#define CMPC_EKF_P0_CURRENT {ekf.s.initial_current_m_s ** 2!r}",
        f"#define CMPC_CONTROL_NAMES {{{names}}}",
        f"#define CMPC_CP_SLOTS {_c_array(slots, None)}   /* (a, b) control indices per CP */",
        f"#define CMPC_LO {_c_array(nmpc.lo)}",
        f"#define CMPC_HI {_c_array(nmpc.hi)}",
        f"#define CMPC_OMEGA_MAX {_c_array(nmpc.omega_max)}",
        f"#define CMPC_NB {len(nmpc.starts)}            /* control blocks (move blocking) */",
        f"#define CMPC_BLOCK_OF {_c_array(nmpc.block_of, None)}   /* the block of each stage */",
        f"#define CMPC_QP_WARM_START {int(bool(nmpc.s.qp_warm_start))}   /* mpc.qp_warm_start */",
        f"#define CMPC_QP_VAR_PERM {_c_array(nmpc._var_perm, None)}   /* warm start: each bound's source */",
        f"#define CMPC_QP_ROW_PERM {_c_array(nmpc._row_perm, None)}   /* ... and each row's */",
        f"#define CMPC_QP_FIXED_ROWS {nmpc.A_fixed_v.shape[0]}   /* octagon and rate rows, then the soft rows */",
        f"#define CMPC_A_FIXED {_c_array(nmpc.A_fixed_v.ravel(), '{:.17g}')}   /* their matrix, row-major */",
        "#endif", ""]
    return "\n".join(lines)


def write_library(nmpc, ekf, out: Path) -> dict:
    """Write the C sources, headers and build files of ``nmpc`` and ``ekf`` into ``out``."""
    if nmpc.s.mode != "rti" or nmpc.s.qp_solver != "daqp":
        raise ValueError("the C library is the real-time iteration with DAQP (mode: rti, qp_solver: daqp)")
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = {}
    for name, fn in functions(nmpc, ekf).items():
        fname = f"cmpc_gen_{name[3:]}.c"
        cg = ca.CodeGenerator(fname, {"with_header": True})
        cg.add(fn)
        cg.generate(str(out) + os.sep)
        path = out / fname
        path.write_text(path.read_text().replace("#include <daqp/api.h>", '#include "api.h"'))
        sizes[fname] = path.stat().st_size
    headers = sorted(p.name for p in out.glob("cmpc_gen_*.h"))
    (out / "cmpc_gen.h").write_text("".join(f'#include "{h}"\n' for h in headers))
    (out / "cmpc_config.h").write_text(config_header(nmpc, ekf))
    data = _data_dir()
    for name in TEMPLATES:
        shutil.copyfile(data / name, out / name)
    if (out / "daqp").exists():
        shutil.rmtree(out / "daqp")
    shutil.copytree(data / "daqp", out / "daqp")
    return {"files": sorted(p.name for p in out.iterdir()), "generated_bytes": sizes,
            "write_s": time.perf_counter() - t0}


def _compile_jobs(src: Path, flags) -> list[tuple[list[str], Path]]:
    cc = os.environ.get("CC", "cc")
    jobs = []
    for c_file in sorted(src.glob("cmpc_gen_*.c")) + [src / "cmpc.c"]:
        obj = c_file.with_suffix(".o")
        extra = QP_EXTRA_FLAGS if c_file.name == "cmpc.c" else ()    # its Hessian product: small, hot
        jobs.append(([cc, *flags, *extra, "-fPIC", f"-I{src}", f"-I{src / 'daqp' / 'include'}", "-c", str(c_file),
                      "-o", str(obj)], obj))
    for c_file in sorted((src / "daqp" / "src").glob("*.c")) + [src / "cmpc_qp.c"]:
        obj = c_file.with_suffix(".o")
        jobs.append(([cc, *flags, *QP_EXTRA_FLAGS, "-fPIC", f"-I{src}", f"-I{src / 'daqp' / 'include'}", "-include",
                      str(src / "cmpc_alloc.h"), "-c", str(c_file), "-o", str(obj)], obj))
    # the largest (generated) files first, so the parallel builds finish together
    jobs.sort(key=lambda j: -Path(j[0][-3]).stat().st_size)
    return jobs


def build(src: Path, flags=EXPORT_FLAGS, parallel: int | None = None) -> dict:
    """Compile ``src`` (written by :func:`write_library`) into ``src/libcmpc.so``; the same
    commands as its Makefile, run ``parallel`` at a time (default: the cores)."""
    src = Path(src)
    t0 = time.perf_counter()
    jobs = _compile_jobs(src, tuple(flags))
    parallel = parallel or os.cpu_count() or 1
    running, pending = [], list(jobs)
    while pending or running:
        while pending and len(running) < parallel:
            cmd, obj = pending.pop(0)
            running.append((subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE), cmd))
        proc, cmd = running.pop(0)
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise RuntimeError(f"C build failed: {' '.join(cmd[:3])} ...: {err.decode(errors='replace')[:400]}")
    lib = src / LIBRARY
    link = [os.environ.get("CC", "cc"), "-shared", *[str(o) for _, o in jobs], "-o", str(lib), "-lm"]
    proc = subprocess.run(link, capture_output=True)
    if proc.returncode != 0:
        raise RuntimeError(f"C link failed: {proc.stderr.decode(errors='replace')[:400]}")
    return {"library": str(lib), "flags": " ".join(flags), "compile_s": time.perf_counter() - t0}


def cached_library(nmpc, ekf, flags=EXPORT_FLAGS) -> tuple:
    """The compiled library of ``nmpc`` and ``ekf`` loaded (``ctypes.CDLL``) and build info:
    written, hashed and built once into the JIT cache, checked against its checksum on every
    load like the OCP's libraries (:func:`cyclo_ocp.ocp.jit.load_cached_library`)."""
    import ctypes

    from ..ocp.jit import JIT_CACHE, load_cached_library

    with tempfile.TemporaryDirectory(prefix="cmpc_") as tmp:
        info = write_library(nmpc, ekf, Path(tmp))
        h = hashlib.sha1()
        for p in sorted(Path(tmp).rglob("*")):
            if p.is_file():
                h.update(p.name.encode())
                h.update(p.read_bytes())
        h.update((ca.__version__ + " ".join(flags) + " qp " + " ".join(QP_EXTRA_FLAGS)).encode())

        def _build(scratch: Path) -> Path:
            info.update(build(Path(tmp), flags))
            return Path(info["library"])

        lib, cached = load_cached_library(JIT_CACHE / f"cmpc_{h.hexdigest()[:20]}.so", _build, ctypes.CDLL)
        info["cached"] = cached
        if cached:
            info["compile_s"] = 0.0
        return lib, info


__all__ = ["write_library", "build", "cached_library", "config_header", "arena_bytes"]
