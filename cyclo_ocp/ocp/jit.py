"""Compiled evaluation of the per-point functions: CasADi C code built with the C compiler, cached.

The C code comes from CasADi's code generator; the library is built with the system C
compiler (``CC``, default ``cc``), cached on disk under a hash of the generated code, the
CasADi version and the flags (so a changed model, force map or coefficient never reuses a
stale library: the coefficients are literals of the code), and loaded with
:func:`casadi.external`. Without a compiler the CasADi virtual machine is kept.

Flags (``CYCLO_OCP_JIT_FLAGS``, default :data:`JIT_FLAGS`): measured on the CP vehicle's
point Hessian (30k instructions, about 1.25 MB of C; 2-core machine), gcc ``-O1`` takes
12-20 s to build and ``-O0`` 2-3 s, and the ``-O0`` code evaluates the NLP Hessian 3.7x
slower (17 against 4.5 ms at N = 50, 2026-12); the
time goes to register allocation of the one long straight-line function, so flags such
as ``-fira-region=one`` gain little. :func:`maybe_jit` defaults to ``-O1``
(:data:`JIT_FLAGS`: small functions, evaluated many times, e.g. by the MPC); the OCP
transcription to ``-O0`` (:data:`OCP_JIT_FLAGS`: a first solve of a CP problem builds in
seconds, see ``docs/speed.md``). ``CYCLO_OCP_JIT_FLAGS`` overrides both.
Several functions given to :func:`jit_many` compile in parallel (one process per core).

Upgrades (the OCP's ``-O0`` libraries): :func:`jit_many` with ``upgrade=('-O1',)`` uses a
cached ``-O1`` library when there is one; otherwise it builds ``-O0`` now and starts one
detached, low-priority (``nice``) background job that builds the ``-O1`` libraries into the
cache, so the next transcription of the same functions (a replan, a second solve of the
problem) evaluates about 3x faster without anyone waiting for the slow build.
``CYCLO_OCP_JIT_UPGRADE`` sets the upgrade flags (``0`` or empty: no upgrades).

Integrity: each cached library has its SHA-256 checksum beside it (``<name>.so.sha256``,
:mod:`cyclo_ocp.ocp.jit_files`), checked before every load; a library that fails (no
checksum, truncated, corrupted) is rebuilt and replaced with a warning naming it, so a
damaged cache never crashes a run. A cache that cannot be written (read-only) gets one
warning; its missing libraries are built in a temporary directory for the run only.

``CYCLO_OCP_JIT=0`` turns compilation off everywhere (the ``auto`` default of
:class:`~cyclo_ocp.ocp.transcription.DirectCollocation` then keeps the VM).
"""

from __future__ import annotations

import hashlib
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import casadi as ca

from .. import runtime
from . import jit_files

JIT_CACHE = Path(os.environ.get("CYCLO_OCP_JIT_CACHE", Path.home() / ".cache" / "cyclo_ocp" / "jit"))
JIT_FLAGS = ("-O1",)
# The OCP transcription's default: its point Hessians are the largest functions, built
# once per problem, and a first solve pays their build (see the module docstring).
OCP_JIT_FLAGS = ("-O0",)
# ... and the flags its background upgrades build (see the module docstring)
OCP_UPGRADE_FLAGS = ("-O1",)
_LINK = ("-fPIC", "-shared")
_LOCK_STALE_S = 3600.0  # a lock older than this is from a build that died


def upgrade_flags(default: tuple[str, ...] = OCP_UPGRADE_FLAGS) -> tuple[str, ...] | None:
    """Background-upgrade flags: ``CYCLO_OCP_JIT_UPGRADE`` (``0``/empty: none) or ``default``."""
    env = os.environ.get("CYCLO_OCP_JIT_UPGRADE")
    if env is None:
        return tuple(default) if default else None
    env = env.strip()
    return None if env in ("", "0") else tuple(env.split())


def jit_flags(default: tuple[str, ...] = JIT_FLAGS) -> tuple[str, ...]:
    """Optimisation flags: ``CYCLO_OCP_JIT_FLAGS`` (space separated) or ``default``."""
    env = os.environ.get("CYCLO_OCP_JIT_FLAGS")
    return tuple(env.split()) if env else tuple(default)


def compiler() -> str | None:
    """The C compiler's path (``CC`` or ``cc``), None if there is none or ``CYCLO_OCP_JIT=0``."""
    if os.environ.get("CYCLO_OCP_JIT", "1") == "0":
        return None
    return shutil.which(os.environ.get("CC", "cc"))


def jit_enabled(jit) -> bool:
    """Resolve a ``jit`` setting: True/False as given, ``'auto'``/None: a compiler exists."""
    if jit in (None, "auto"):
        return compiler() is not None
    return bool(jit)


def _source(fn: ca.Function) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{fn.name()}.c", {"with_header": False})
        cg.add(fn)
        cg.generate(tmp + os.sep)
        return Path(tmp, f"{fn.name()}.c").read_text()


def library_path(fn: ca.Function, flags: tuple[str, ...] | None = None, source: str | None = None) -> Path:
    """Where the compiled ``fn`` is cached: name plus a hash of its C code, CasADi version, flags."""
    flags = jit_flags() if flags is None else tuple(flags)
    src = _source(fn) if source is None else source
    key = hashlib.sha1("\n".join([src, ca.__version__, " ".join(flags + _LINK)]).encode()).hexdigest()[:20]
    return JIT_CACHE / f"{fn.name()}_{key}.so"


def _compile_command(cc: str, flags: tuple[str, ...], c_file: Path, out: Path) -> list[str]:
    """The one compiler invocation of every build (foreground and background)."""
    return [cc, *flags, *_LINK, str(c_file), "-o", str(out), "-lm"]


def _start_build(src: str, scratch: Path, i: int, flags: tuple[str, ...]):
    """Compile ``src`` into ``scratch`` (a private directory): (output path, process)."""
    c_file = scratch / f"f{i}.c"
    c_file.write_text(src)
    out = scratch / f"f{i}.so"
    cmd = _compile_command(os.environ.get("CC", "cc"), flags, c_file, out)
    return out, subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _cached(lib: Path, bad: dict) -> bool:
    """``lib`` is in the cache and matches its checksum; a damaged one is noted in ``bad``."""
    if lib in bad:
        return False
    data, why = jit_files.read_verified(lib)
    if why is not None:
        bad[lib] = why
    return data is not None


def _unwritable(cache: Path) -> str | None:
    """Why ``cache`` cannot take new libraries (None: it can); tried, not guessed from modes.

    A probe file is created and removed: permission bits say nothing for root, and a
    read-only mount or a full disk shows only when writing.
    """
    try:
        cache.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".probe.", dir=cache)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _build_all(todo: dict, flags: tuple[str, ...], scratch: Path, store: bool) -> tuple[dict, dict]:
    """Build ``todo`` (library -> C source) in parallel in ``scratch``; store them if ``store``.

    Returns (built: library -> its private output in ``scratch``, failed: library -> the
    compiler's last words). A compiler still running when this is left (an error, an
    interrupt) is killed, so no process outlives the call.
    """
    ncpu = max(os.cpu_count() or 1, 1)
    pending, running, built, failed = list(enumerate(todo.items())), [], {}, {}
    try:
        while pending or running:
            while pending and len(running) < ncpu:
                i, (lib, src) = pending.pop(0)
                running.append((lib, *_start_build(src, scratch, i, flags)))
            lib, out, proc = running[0]
            _, err = proc.communicate(timeout=3600)
            running.pop(0)
            if proc.returncode != 0:
                failed[lib] = err.decode(errors="replace")[-300:]
                continue
            built[lib] = out
            if store:
                try:
                    jit_files.install(out, lib)
                except OSError as exc:  # e.g. a full disk: this run still uses the build
                    warnings.warn(f"JIT cache {JIT_CACHE}: could not store {lib.name} ({exc})")
    finally:
        for _, _, proc in running:
            proc.kill()
            proc.wait()
    return built, failed


def _load(fn: ca.Function, lib: Path, built: dict, scratch: Path) -> ca.Function:
    """``fn``'s compiled library loaded: a fresh build, or the cached bytes once verified.

    A cached library is read and checked in one go and loaded from a private copy of the
    checked bytes, so a file changed between check and load is never loaded. Falls back
    to ``fn`` (the VM), with a warning naming the file, when it cannot be loaded.
    """
    path = built.get(lib)
    if path is None:
        data, why = jit_files.read_verified(lib)
        if data is None:
            warnings.warn(f"JIT cache: {lib} changed while in use ({why or 'removed'}); "
                          f"using the CasADi VM for {fn.name()}")
            return fn
        # a new file each time: a copy already loaded must never be rewritten under its mapping
        fd, name = tempfile.mkstemp(prefix=f"{fn.name()}.", suffix=".so", dir=scratch)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        path = Path(name)
    try:
        return ca.external(fn.name(), str(path))
    except RuntimeError as exc:
        warnings.warn(f"JIT: cannot load {lib} ({str(exc).strip().splitlines()[-1][:200]}); "
                      f"using the CasADi VM for {fn.name()}")
        return fn


def _plural(n: int, word: str) -> str:
    return f"{n} {word}" + ("" if n == 1 else "s")


def jit_many(fns, flags: tuple[str, ...] | None = None, stats: dict | None = None,
             upgrade: tuple[str, ...] | None = None) -> list:
    """Each function compiled (cached), the builds run in parallel; VM functions on failure.

    ``upgrade``: better flags whose cached library is preferred; the missing ones are
    built by one detached background job after this call's own builds (see the module
    docstring). ``stats`` (a dict, updated): ``compile_s`` wall time spent building,
    ``built`` and ``cached`` counts, ``flags`` (those of the libraries in use),
    ``upgrades_started``.

    Every cached library is checked against the checksum beside it before it is loaded
    (:mod:`cyclo_ocp.ocp.jit_files`); a damaged one (no checksum, truncated, corrupted)
    is rebuilt and replaced, with one warning naming the files. A cache that cannot be
    written gets one warning, and the builds are used for this run only. Nothing is left
    in the temporary directory.
    """
    fns = list(fns)
    flags = jit_flags() if flags is None else tuple(flags)
    upgrade = None if upgrade is None or tuple(upgrade) == flags else tuple(upgrade)
    st = stats if stats is not None else {}
    for k in ("compile_s", "built", "cached", "upgrades_started"):
        st.setdefault(k, 0)
    st["flags"] = " ".join(flags)
    if not fns:
        return []
    if compiler() is None:
        warnings.warn("no C compiler (CC/cc) or CYCLO_OCP_JIT=0: using the CasADi VM")
        return fns
    t0 = time.perf_counter()
    scratch = None
    try:
        libs, todo, later, used, bad = [], {}, {}, set(), {}
        for fn in fns:
            src = _source(fn)
            up = library_path(fn, upgrade, src) if upgrade else None
            if up is not None and _cached(up, bad):
                libs.append(up)
                used.add(" ".join(upgrade))
                continue
            lib = library_path(fn, flags, src)
            libs.append(lib)
            used.add(" ".join(flags))
            if lib not in todo and not _cached(lib, bad):
                todo[lib] = src
            if up is not None:
                later[up] = src
        st["flags"] = " + ".join(sorted(used))
        if bad:
            warnings.warn("JIT cache: rebuilding " + "; ".join(f"{lib}: {why}" for lib, why in bad.items()))
        ro = _unwritable(JIT_CACHE) if todo else None
        if ro is not None:
            warnings.warn(f"JIT cache {JIT_CACHE} is not writable ({ro}): "
                          f"{_plural(len(todo), 'library')} built for this run only")
            later = {}  # the background job could not store them either
        scratch = Path(tempfile.mkdtemp(prefix="cyclo_jit_"))
        runtime.register_temporary(scratch)  # an interrupted run removes it (its compilers are ended)
        built, failed = _build_all(todo, flags, scratch, store=ro is None)
        st["built"] += len(built)
        st["cached"] += len(fns) - len(todo)
        if later:
            try:  # an upgrade that cannot start must not cost the libraries just built
                st["upgrades_started"] += _start_background_upgrade(later, upgrade)
            except (OSError, subprocess.SubprocessError) as exc:
                warnings.warn(f"background {' '.join(upgrade)} build not started ({exc})")
        out_fns = []
        for fn, lib in zip(fns, libs):
            if lib in failed:
                warnings.warn(f"JIT compilation of {fn.name()} failed ({failed[lib]}); using the CasADi VM")
                out_fns.append(fn)
            else:
                out_fns.append(_load(fn, lib, built, scratch))
        return out_fns
    except (OSError, subprocess.SubprocessError, RuntimeError) as exc:  # keep the VM
        warnings.warn(f"JIT compilation failed ({exc}); using the CasADi VM")
        return fns
    finally:
        if scratch is not None:  # the loaded libraries stay mapped after their files go
            shutil.rmtree(scratch, ignore_errors=True)
            runtime.unregister_temporary(scratch)
        st["compile_s"] += time.perf_counter() - t0


def _start_background_upgrade(todo: dict, flags: tuple[str, ...]) -> int:
    """One detached, niced shell job building ``todo`` (library -> C source) one after another.

    Each library is compiled in the job's scratch directory and installed with its
    checksum by :func:`cyclo_ocp.ocp.jit_files.install` (run by path, standard library
    only: atomic, checksum first), a lock file per library keeps concurrent processes from
    building it twice, and the scratch directory is removed at the end. Returns how many
    builds it took on.
    """
    cc = compiler()
    if cc is None:
        return 0
    tmp = Path(tempfile.mkdtemp(prefix="cyclo_jit_up_"))
    steps, locks = [], []
    for i, (lib, src) in enumerate(todo.items()):
        lock = lib.with_name(lib.name + ".building")
        try:
            if lock.exists() and time.time() - lock.stat().st_mtime > _LOCK_STALE_S:
                lock.unlink()
            os.close(os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except OSError:
            continue  # another process is building it (or cannot lock: skip)
        locks.append(lock)
        c_file = tmp / f"f{i}.c"
        c_file.write_text(src)
        out = tmp / f"f{i}.so"
        build = _compile_command(cc, flags, c_file, out)
        store = [sys.executable, "-I", str(Path(jit_files.__file__).resolve()), "install", str(out), str(lib)]
        steps.append(f"{{ {_sh(build)} && {_sh(store)}; rm -f {_sh([str(lock)])}; }}")
    if not steps:
        shutil.rmtree(tmp, ignore_errors=True)
        return 0
    script = "; ".join(steps) + f"; rm -rf {shlex.quote(str(tmp))}"
    nice = shutil.which("nice")
    cmd = ([nice, "-n", "19"] if nice else []) + ["sh", "-c", script]
    try:
        subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         start_new_session=True)
    except (OSError, subprocess.SubprocessError):
        # no job will remove them: locks left behind would make waiters wait for nothing
        for lock in locks:
            lock.unlink(missing_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return len(steps)


def _sh(args: list[str]) -> str:
    return " ".join(shlex.quote(a) for a in args)


def upgrades_pending(cache: Path | None = None) -> int:
    """Number of background builds still running (their lock files in the cache)."""
    root = JIT_CACHE if cache is None else Path(cache)
    now, n = time.time(), 0
    for lock in root.glob("*.building") if root.exists() else ():
        try:
            n += now - lock.stat().st_mtime <= _LOCK_STALE_S
        except FileNotFoundError:  # the build finished between the listing and the stat
            pass
    return n


def wait_for_upgrades(timeout: float = 600.0, poll: float = 0.5) -> bool:
    """Wait until no background build is running (True) or ``timeout`` seconds pass (False)."""
    t_end = time.monotonic() + timeout
    while upgrades_pending():
        if time.monotonic() > t_end:
            return False
        time.sleep(poll)
    return True


def load_cached_library(lib: Path, build, loader):
    """A library cached outside :func:`jit_many` (the NMPC's C code), with the same guarantees.

    ``lib`` (a file in the JIT cache) is loaded from a private copy of its verified bytes
    (:func:`jit_files.read_verified`); when it is missing or damaged (one warning naming it)
    ``build(scratch)`` makes it (returns the built file, or None when it cannot) and it is
    stored with its checksum (:func:`jit_files.install`), or used for this run only when the
    cache cannot be written (one warning). ``loader(path)`` maps the file (``ctypes.CDLL``);
    the copy is removed after loading, the mapping stays. Returns ``(loader's result or None,
    whether the cached library was used)``.
    """
    lib = Path(lib)
    scratch = Path(tempfile.mkdtemp(prefix="cyclo_lib_"))
    runtime.register_temporary(scratch)  # an interrupted run removes it
    try:
        data, why = jit_files.read_verified(lib)
        if why is not None:
            warnings.warn(f"JIT cache: rebuilding {lib}: {why}")
        if data is not None:
            path = scratch / lib.name
            path.write_bytes(data)
            return loader(path), True
        path = build(scratch)
        if path is None:
            return None, False
        ro = _unwritable(lib.parent)
        if ro is None:
            jit_files.install(path, lib)
        else:
            warnings.warn(f"JIT cache {lib.parent} is not writable ({ro}): {lib.name} built for this run only")
        return loader(path), False
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
        runtime.unregister_temporary(scratch)


def maybe_jit(fn: ca.Function, flags: tuple[str, ...] | None = None, stats: dict | None = None) -> ca.Function:
    """``fn`` compiled to a shared library (cached by a hash of its C code), else ``fn``."""
    return jit_many([fn], flags, stats)[0]


def with_vm_derivatives(compiled: ca.Function, vm: ca.Function) -> ca.Function:
    """``compiled`` for values, differentiable: first derivatives come from ``vm``.

    A compiled library carries no derivatives; CasADi's nlpsol still differentiates the
    constraints once (its ``nlp_grad``, for the final multipliers) even when the
    Jacobian and Hessian are given. The wrapper is a non-inlined MX function whose
    derivatives (Jacobian, forward and reverse, hence any order) are the VM function's.
    """
    if compiled is vm:
        return vm
    args = [ca.MX.sym(vm.name_in(i), vm.sparsity_in(i)) for i in range(vm.n_in())]
    name = vm.name()
    outs = compiled(*args)
    outs = list(outs) if isinstance(outs, (list, tuple)) else [outs]
    # directional derivatives of any order/count go through the VM Jacobian
    return ca.Function(name, args, outs, vm.name_in(), vm.name_out(),
                       {"never_inline": True, "enable_forward": False, "enable_reverse": False,
                        "cache": {f"jac_{name}": vm.jacobian(), f"adj1_{name}": vm.reverse(1),
                                  f"fwd1_{name}": vm.forward(1)}})
