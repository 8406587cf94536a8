"""The JIT cache cannot crash a run: damaged libraries are found before loading and rebuilt.

Every test uses its own cache (``JIT_CACHE`` patched, or ``CYCLO_OCP_JIT_CACHE`` for the
subprocess) and its own temporary directory, so nothing here touches the shared cache and
leftovers in the temporary directory are seen.
"""

import os
import shutil
import subprocess
import sys
import tempfile
import textwrap
import warnings
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cyclo_ocp.ocp import jit as jitmod
from cyclo_ocp.ocp import jit_files

needs_cc = pytest.mark.skipif(jitmod.compiler() is None, reason="no C compiler")
X0 = [0.3, -1.2, 0.7]


def _probe(name: str = "cache_probe") -> ca.Function:
    x = ca.SX.sym("x", 3)
    return ca.Function(name, [x], [ca.vertcat(ca.sin(x[0]) * x[1], ca.exp(x[2]) - x[0] ** 3, ca.dot(x, x))])


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A private cache and temporary directory; yields the cache."""
    root = tmp_path / "jit"
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(jitmod, "JIT_CACHE", root)
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    yield root
    assert not list(scratch.iterdir()), "left in the temporary directory"


def _compile(fn, **kw):
    """``fn`` through jit_many, the warnings and stats it gave."""
    st = {}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = jitmod.jit_many([fn], ("-O0",), stats=st, **kw)[0]
    return out, [str(w.message) for w in caught if issubclass(w.category, UserWarning)], st


def _no_leftovers(root: Path) -> None:
    names = [p.name for p in root.iterdir()]
    assert not [n for n in names if n.endswith((".part", ".building")) or n.startswith(".probe")], names


def _damage(lib: Path, how: str) -> None:
    if how == "corrupt_middle":  # the ELF header stays valid: the loader would map it
        data = bytearray(lib.read_bytes())
        n = len(data)
        data[n // 4: 3 * n // 4] = b"\xab" * (3 * n // 4 - n // 4)
        lib.write_bytes(bytes(data))
    elif how == "truncate_half":
        os.truncate(lib, lib.stat().st_size // 2)
    elif how == "no_checksum":
        jit_files.checksum_path(lib).unlink()


@needs_cc
@pytest.mark.parametrize("how", ["truncate_half", "no_checksum"])  # corrupt_middle: in its own process below
def test_damaged_library_is_rebuilt_with_a_warning(cache, how):
    fn = _probe()
    first, msgs, st = _compile(fn)
    assert first.class_name() == "External" and st["built"] == 1 and not msgs
    lib = jitmod.library_path(fn, ("-O0",))
    good = lib.read_bytes()
    assert jit_files.read_verified(lib) == (good, None)
    _damage(lib, how)
    assert jit_files.read_verified(lib)[0] is None  # refused before any load
    again, msgs, st = _compile(fn)
    assert st["built"] == 1 and st["cached"] == 0
    assert len(msgs) == 1 and str(lib) in msgs[0] and "rebuilding" in msgs[0], msgs
    assert again.class_name() == "External"
    assert np.array_equal(np.asarray(again(X0)), np.asarray(fn(X0)))
    data, why = jit_files.read_verified(lib)
    assert why is None and data is not None and len(data) == len(good)
    # and the next run takes it from the cache, silently
    _, msgs, st = _compile(fn)
    assert st["cached"] == 1 and st["built"] == 0 and not msgs
    _no_leftovers(cache)


@needs_cc
def test_corrupted_library_does_not_crash_a_process(cache, tmp_path):
    """The case that used to end in a segmentation fault (exit 139), in a process of its own."""
    fn = _probe("crash_probe")
    _compile(fn)
    lib = jitmod.library_path(fn, ("-O0",))
    _damage(lib, "corrupt_middle")
    script = textwrap.dedent(f"""
        import casadi as ca
        from cyclo_ocp.ocp import jit
        x = ca.SX.sym("x", 3)
        fn = ca.Function("crash_probe", [x], [ca.vertcat(ca.sin(x[0]) * x[1], ca.exp(x[2]) - x[0] ** 3,
                                                          ca.dot(x, x))])
        out = jit.jit_many([fn], ("-O0",))[0]
        print(out.class_name(), *(float(v) for v in out({X0}).full().ravel()))
    """)
    env = dict(os.environ, CYCLO_OCP_JIT_CACHE=str(cache), TMPDIR=tempfile.gettempdir(),
               CYCLO_OCP_JIT_UPGRADE="0", PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    run = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    name, *values = run.stdout.split()
    assert name == "External" and np.allclose([float(v) for v in values], np.asarray(fn(X0)).ravel(),
                                              rtol=1e-15, atol=0)
    assert str(lib) in run.stderr and "checksum mismatch" in run.stderr
    assert jit_files.read_verified(lib)[1] is None  # replaced by a good one


@needs_cc
def test_unwritable_cache_builds_for_the_run_with_one_warning(cache, tmp_path, monkeypatch):
    """A cache path that cannot be created (under a file: refused even to root)."""
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    monkeypatch.setattr(jitmod, "JIT_CACHE", blocker / "jit")
    fn = _probe("ro_probe")
    out, msgs, st = _compile(fn, upgrade=("-O1",))
    assert out.class_name() == "External" and st["built"] == 1 and st["upgrades_started"] == 0
    assert len(msgs) == 1 and str(blocker / "jit") in msgs[0] and "not writable" in msgs[0], msgs
    assert np.array_equal(np.asarray(out(X0)), np.asarray(fn(X0)))


@needs_cc
@pytest.mark.parametrize("how", ["chmod", "simulated"])
def test_read_only_cache_uses_its_libraries_and_builds_the_rest(cache, monkeypatch, how):
    """``chmod``: a real read-only folder (skipped as root, who writes there anyway);
    ``simulated``: the cache reports itself unwritable and any store would fail the test."""
    if how == "chmod" and hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("root writes into a read-only (chmod) directory; see the 'simulated' case")
    kept, new = _probe("kept_probe"), _probe("new_probe")
    _compile(kept)
    if how == "simulated":
        monkeypatch.setattr(jitmod, "_unwritable", lambda root: "Read-only file system")
        monkeypatch.setattr(jit_files, "install", lambda *a: pytest.fail("wrote into a read-only cache"))
    else:
        os.chmod(cache, 0o555)
    try:
        before = sorted(p.name for p in cache.iterdir())
        st = {}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            outs = jitmod.jit_many([kept, new], ("-O0",), stats=st, upgrade=("-O1",))
        msgs = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
        assert [o.class_name() for o in outs] == ["External", "External"]
        assert st["cached"] == 1 and st["built"] == 1 and st["upgrades_started"] == 0
        assert len(msgs) == 1 and str(cache) in msgs[0] and "not writable" in msgs[0], msgs
        assert sorted(p.name for p in cache.iterdir()) == before
        for out, fn in zip(outs, (kept, new)):
            assert np.array_equal(np.asarray(out(X0)), np.asarray(fn(X0)))
    finally:
        os.chmod(cache, 0o755)


@needs_cc
def test_background_upgrade_writes_a_verified_checksum(cache):
    fn = _probe("upgrade_checksum_probe")
    _, msgs, st = _compile(fn, upgrade=("-O1",))
    assert st["upgrades_started"] == 1 and not msgs
    assert jitmod.wait_for_upgrades(timeout=60.0, poll=0.05)
    up = jitmod.library_path(fn, ("-O1",))
    data, why = jit_files.read_verified(up)
    assert why is None and data is not None
    _no_leftovers(cache)
    # a damaged upgrade is not loaded: the -O0 library serves and the job rebuilds it
    _damage(up, "truncate_half")
    out, msgs, st = _compile(fn, upgrade=("-O1",))
    assert st["flags"] == "-O0" and st["upgrades_started"] == 1
    assert len(msgs) == 1 and str(up) in msgs[0], msgs
    assert np.array_equal(np.asarray(out(X0)), np.asarray(fn(X0)))
    assert jitmod.wait_for_upgrades(timeout=60.0, poll=0.05)
    assert jit_files.read_verified(up)[1] is None


def test_install_is_all_or_nothing(tmp_path):
    built = tmp_path / "built.so"
    built.write_bytes(b"\x7fELF" + bytes(range(256)) * 10)
    lib = tmp_path / "cache" / "f_abc.so"
    with pytest.raises(OSError):  # no cache folder: nothing half-written anywhere
        jit_files.install(built, lib)
    assert not (tmp_path / "cache").exists()
    lib.parent.mkdir()
    jit_files.install(built, lib)
    assert jit_files.read_verified(lib) == (built.read_bytes(), None)
    assert sorted(p.name for p in lib.parent.iterdir()) == ["f_abc.so", "f_abc.so.sha256"]
    assert jit_files.read_verified(lib.with_name("other.so")) == (None, None)  # a plain miss
    # the script form the background job runs (by path, standard library only)
    shutil.copyfile(built, tmp_path / "again.so")
    run = subprocess.run([sys.executable, "-I", jit_files.__file__, "install", str(tmp_path / "again.so"),
                          str(lib.with_name("g.so"))], capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stderr
    assert jit_files.read_verified(lib.with_name("g.so"))[1] is None


def test_libraries_outside_jit_many_are_verified_rebuilt_and_kept_for_the_run(cache, tmp_path):
    """load_cached_library (the NMPC's DAQP and C step): a miss builds and stores with a
    checksum, a hit loads the verified bytes without building, a damaged file is rebuilt with
    one warning naming it, and an unwritable cache still gives the run its library."""
    builds = []

    def build(scratch: Path) -> Path:
        builds.append(scratch)
        out = scratch / "libx.so"
        out.write_bytes(b"\x7fELF library bytes " * 50)
        return out

    lib = cache / "libx_abc.so"
    read = lambda p: p.read_bytes()  # noqa: E731 - the loader: what would be mapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first, cached1 = jitmod.load_cached_library(lib, build, read)
        second, cached2 = jitmod.load_cached_library(lib, build, read)
        assert not caught
        _damage(lib, "truncate_half")
        third, cached3 = jitmod.load_cached_library(lib, build, read)
    assert (cached1, cached2, cached3) == (False, True, False) and len(builds) == 2
    assert first == second == third and jit_files.read_verified(lib)[0] == first
    assert len(caught) == 1 and str(lib) in str(caught[0].message) and "rebuilding" in str(caught[0].message)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fourth, _ = jitmod.load_cached_library(blocker / "jit" / "libx.so", build, read)
    assert fourth == first and len(caught) == 1 and "not writable" in str(caught[0].message)
    assert jitmod.load_cached_library(cache / "liby.so", lambda scratch: None, read) == (None, False)
