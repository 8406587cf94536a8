"""Tests of the CP force map, its smooth CasADi surrogate, the fit and the command line."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import types

import casadi as ca
import numpy as np
import pytest

from cyclo_ocp.propeller import fit as cpfit
from cyclo_ocp.propeller import map as cpmap
from cyclo_ocp.propeller.surrogate import (CPSurrogate, bench_surrogate, default_surrogate_path, surrogate_path,
                                           load_surrogate)

R_SYN = 0.1778


def _reference():
    try:
        return importlib.import_module("cyclo_ocp.propeller.reference")
    except ImportError as exc:  # the reference model is written by another engineer
        pytest.skip(f"reference model not importable: {exc}")


# --------------------------------------------------------------------------- synthetic
def _synthetic_module():
    def load_rotor(name):
        return {"radius": R_SYN, "chord": 0.0508, "span": 0.1778, "blades": 4, "rho": 1025.0}

    def evaluate_many(rotor, omega, phase, vx, vz):
        fx, fz, p = cpfit.synthetic_reference(R_SYN, omega, phase, vx, vz)
        om = np.asarray(omega, float)
        with np.errstate(divide="ignore", invalid="ignore"):
            tq = np.where(om != 0, p / om, 0.0)
        return {"fx": fx, "fz": fz, "power": p, "torque": tq, "converged": np.ones(np.size(fx), bool)}

    return types.SimpleNamespace(__name__="synthetic", load_rotor=load_rotor, evaluate_many=evaluate_many)


@pytest.fixture(scope="module")
def synthetic_fit():
    md = cpmap.build_map(n_rpm=15, n_w=9, n_train_random=1500, n_val=400, n_heldout=400,
                         n_symmetry=50, ref=_synthetic_module())
    # margin=0: take the most accurate candidate (checks the fit math, not the size trade-off)
    # the synthetic power is not energy-consistent: this checks the linear ("direct") fit math
    return md, cpfit.fit_map(md, K_force=range(2, 9, 2), K_power=range(2, 9, 2), radial=(0,), margin=0.0,
                             power_form="direct")


def test_synthetic_fit_math(synthetic_fit):
    md, surr = synthetic_fit
    sym = md["provenance"]["reference_symmetry_check"]
    assert sym["rotational_force_max_pct"] < 1e-9 and sym["mirror_force_max_pct"] < 1e-9
    assert sym["mirror_power_max_pct"] < 1e-9 and sym["rotational_power_max_pct"] < 1e-9
    assert surr.status == "ok"
    e = surr.data["errors"]["heldout"]
    # smooth homogeneous target: the basis converges quickly
    assert e["force_rms_pct"] < 0.05 and e["force_worst_pct"] < 0.2
    assert e["power_rms_pct"] < 0.05 and e["power_worst_pct"] < 0.2
    # JSON round trip
    s2 = CPSurrogate(json.loads(json.dumps(surr.data)))
    rng = np.random.default_rng(5)
    pts = cpmap.sample_envelope(50, rng)
    a = surr.numpy_eval(pts["omega"], pts["phase"], pts["vx"], pts["vz"])
    b = s2.numpy_eval(pts["omega"], pts["phase"], pts["vx"], pts["vz"])
    np.testing.assert_array_equal(np.array(a), np.array(b))


def test_parity_rules_are_necessary():
    """A term with the wrong a+b parity breaks the spin mirror (b); the rule is not vacuous."""
    for comp, bad in (("gr", [2, 0, 1, 0]), ("gi", [1, 0, 1, 0]), ("p", [1, 0, 2, 0])):
        terms = cpfit.invariant_terms(3)
        terms[comp] = terms[comp] + [bad]
        coefs = {c: np.zeros(len(terms[c])) for c in terms}
        coefs[comp][-1] = 1.0
        s = CPSurrogate(cpfit._make_surrogate_dict(R_SYN, 0.05, 6.5, terms, coefs, 3, 3, (0,)))
        err = _symmetry_errors(s, np.random.default_rng(1), 20)["b"]
        assert err > 1e-3


# --------------------------------------------------------------------------- helpers
def _surrogates():
    out = []
    p = default_surrogate_path()
    if p.exists():
        out.append(pytest.param("shipped", id="shipped"))
    out.append(pytest.param("synthetic", id="synthetic"))
    return out


@pytest.fixture(params=_surrogates())
def surrogate(request, synthetic_fit):
    if request.param == "shipped":
        return load_surrogate()
    return synthetic_fit[1]


def _symmetry_errors(s: CPSurrogate, rng, n=200) -> dict:
    pts = cpmap.sample_envelope(n, rng)
    om, ph, vx, vz = pts["omega"], pts["phase"], pts["vx"], pts["vz"]
    fx, fz, p = s.numpy_eval(om, ph, vx, vz)
    F = fx + 1j * fz
    V = vx + 1j * vz
    psi = rng.uniform(-10, 10, n)
    Va = V * np.exp(1j * psi)
    ax, az, ap = s.numpy_eval(om, ph + psi, Va.real, Va.imag)
    Vb = np.conj(V)
    bx, bz, bp = s.numpy_eval(-om, np.pi - ph, Vb.real, Vb.imag)
    cx, cz, cp = s.numpy_eval(om, ph + 2 * np.pi * rng.integers(-3, 4, n), vx, vz)
    return {
        "a": max(np.max(np.abs(ax + 1j * az - np.exp(1j * psi) * F)), np.max(np.abs(ap - p))),
        "b": max(np.max(np.abs(np.conj(bx + 1j * bz) - F)), np.max(np.abs(bp - p))),
        "c": max(np.max(np.abs(cx + 1j * cz - F)), np.max(np.abs(cp - p))),
    }


# --------------------------------------------------------------------------- symmetry, smoothness
def test_exact_symmetries(surrogate):
    err = _symmetry_errors(surrogate, np.random.default_rng(11), 300)
    assert err["a"] < 1e-10, err
    assert err["b"] < 1e-10, err
    assert err["c"] < 1e-10, err


def test_casadi_matches_numpy_sx_mx_numbers(surrogate):
    rng = np.random.default_rng(2)
    pts = cpmap.sample_envelope(20, rng)
    ref = np.array(surrogate.numpy_eval(pts["omega"], pts["phase"], pts["vx"], pts["vz"]))
    sym = [ca.SX.sym(n) for n in "abcd"]
    f_sx = ca.Function("f", sym, list(surrogate.casadi_eval(*sym)))
    msym = [ca.MX.sym(n) for n in "abcd"]
    f_mx = ca.Function("g", msym, list(surrogate.casadi_eval(*msym)))
    vsym = ca.SX.sym("w", 4, 1)
    vec = surrogate.casadi_eval(vsym, 0.3, vsym, 0.1)  # vector SX input with scalar numbers
    assert vec[0].shape == (4, 1)
    for k in range(20):
        args = [float(pts[f][k]) for f in ("omega", "phase", "vx", "vz")]
        num = surrogate.casadi_eval(*args)
        assert all(isinstance(v, float) for v in num)
        np.testing.assert_allclose(num, ref[:, k], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(np.array([float(v) for v in f_sx(*args)]), ref[:, k], rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(np.array([float(v) for v in f_mx(*args)]), ref[:, k], rtol=1e-12, atol=1e-9)


def _jac_fun(s):
    x = ca.SX.sym("x", 4)
    y = ca.vertcat(*s.casadi_eval(x[0], x[1], x[2], x[3]))
    return ca.Function("jf", [x], [y, ca.jacobian(y, x)]), ca.Function("hf", [x], [ca.hessian(y[0] + y[1] + y[2], x)[0]])


def test_jacobian_matches_finite_differences(surrogate):
    jf, hf = _jac_fun(surrogate)
    rng = np.random.default_rng(3)
    pts = cpmap.sample_envelope(12, rng)
    X = np.column_stack([pts[f] for f in ("omega", "phase", "vx", "vz")])
    special = np.array([[0.0, 0.4, 0.0, 0.0], [0.0, 2.0, 0.7, -0.3], [20.0, 1.0, 0.0, 0.0],
                        [-15.0, 5.0, 0.0, 0.0], [1e-9, 0.0, 1e-9, 0.0], [0.0, 3.0, 1.5, 0.0]])
    X = np.vstack([X, special])
    peak_f = surrogate.data.get("peaks", {}).get("force_N", 1.0)
    peak_p = surrogate.data.get("peaks", {}).get("power_W", 1.0)
    yscale = np.array([peak_f, peak_f, peak_p])
    h = np.array([1e-4, 1e-5, 1e-5, 1e-5])
    for x in X:
        y, J = (np.array(v) for v in jf(x))
        assert np.all(np.isfinite(J)) and np.all(np.isfinite(np.array(hf(x))))
        Jfd = np.zeros((3, 4))
        for k in range(4):
            dx = np.zeros(4)
            dx[k] = h[k]
            Jfd[:, k] = (np.array(jf(x + dx)[0]) - np.array(jf(x - dx)[0])).ravel() / (2 * h[k])
        # compare in units of (peak output) per (envelope input range)
        xrange_ = np.array([36.65, 2 * np.pi, 1.5, 1.5])
        err = np.abs(J - Jfd) * xrange_[None, :] / yscale[:, None]
        assert err.max() < 1e-6, (x, err.max())


def test_zero_speed_is_finite_and_zero(surrogate):
    jf, hf = _jac_fun(surrogate)
    for ph in (0.0, 1.0, 4.0):
        y, J = (np.array(v) for v in jf([0.0, ph, 0.0, 0.0]))
        assert np.all(np.isfinite(J)) and np.all(np.isfinite(np.array(hf([0.0, ph, 0.0, 0.0]))))
        assert np.all(np.abs(y) < 1e-9), y
    fx, fz, p = surrogate.numpy_eval(0.0, 0.3, 0.0, 0.0)
    assert fx == 0.0 and fz == 0.0 and p == 0.0


def test_no_branches_in_expression(surrogate):
    forbidden = {getattr(ca, n) for n in ("OP_IF_ELSE_ZERO", "OP_FABS", "OP_FMAX", "OP_FMIN", "OP_ATAN2",
                                          "OP_SIGN", "OP_FLOOR", "OP_CEIL", "OP_FMOD", "OP_LT", "OP_LE",
                                          "OP_EQ", "OP_NE", "OP_NOT", "OP_AND", "OP_OR", "OP_COPYSIGN")
                 if hasattr(ca, n)}
    jf, hf = _jac_fun(surrogate)
    for f in (surrogate.function, jf, hf):
        ops = {f.instruction_id(k) for k in range(f.n_instructions())}
        assert not (ops & forbidden), f.name()
    text = str(ca.vertcat(*surrogate.casadi_eval(*[ca.SX.sym(n) for n in "wgxz"])))
    for word in ("if_else", "fabs", "fmax", "fmin", "atan2", "sign", "floor"):
        assert word not in text


# --------------------------------------------------------------------------- shipped coefficients
def _shipped():
    p = default_surrogate_path()
    assert p.exists(), f"{p} missing: run 'python -m cyclo_ocp.propeller map' then 'fit'"
    return load_surrogate()


def test_shipped_not_stale():
    _reference()
    s = _shipped()
    current, files = cpmap.reference_hash()
    assert s.data["reference"]["source_sha256"] == current, (
        "reference model changed since the surrogate was fitted: run "
        "'python -m cyclo_ocp.propeller map' then 'python -m cyclo_ocp.propeller fit'")
    for key in ("reference", "rotor", "grid", "basis", "coefficients", "errors", "created", "peaks"):
        assert key in s.data
    assert abs(s.R - cpfit.rotor_radius(s.data["rotor"])) < 1e-12


def test_shipped_fit_status_ok():
    s = _shipped()
    assert s.data["status"] == "ok", s.data["errors"]["heldout"]


def test_shipped_accuracy_against_fresh_reference():
    ref = _reference()
    s = _shipped()
    rotor = ref.load_rotor("uuv")
    assert abs(cpfit.rotor_radius(rotor) - s.R) < 1e-12
    pts = cpmap.sample_envelope(300, np.random.default_rng(987654))
    # include the corners of the envelope, where the largest forces live
    pts = {k: np.concatenate([v, c]) for (k, v), c in zip(pts.items(), (
        np.array([350, -350, 350, -350, 350, 0]) * np.pi / 30, np.array([0.3, 1.7, 4.0, 5.5, 2.2, 1.0]),
        np.array([1.5, -1.5, 0.0, 1.06, 0.0, 1.5]), np.array([0.0, 0.0, 1.5, -1.06, 0.0, 0.0])))}
    out = cpmap.evaluate_reference(ref, rotor, pts)
    ok = out["converged"]
    # unconverged reference iterates are not a target; they must stay rare
    assert ok.mean() > 0.9, f"{(~ok).sum()} reference points did not converge"
    F = np.hypot(out["fx"], out["fz"])[ok]
    peak_f = max(s.data["peaks"]["force_N"], F.max())
    peak_p = max(s.data["peaks"]["power_W"], np.abs(out["power"][ok]).max())
    rep = cpfit.error_report(s, pts["omega"], pts["phase"], pts["vx"], pts["vz"], out["fx"], out["fz"],
                             out["power"], peak_f, peak_p, mask=ok)
    assert rep["force_rms_pct"] <= 2.0, rep
    assert rep["force_worst_pct"] <= 5.0, rep
    assert rep["power_rms_pct"] <= 2.0, rep
    assert rep["power_worst_pct"] <= 5.0, rep


def test_shipped_accuracy_on_stored_heldout_set():
    s = _shipped()
    if not cpmap.default_map_path().exists():
        pytest.skip("map not shipped")
    md = cpmap.load_map()
    h = md["sets"]["heldout"]
    ok = h["converged"].astype(bool)
    rep = cpfit.error_report(s, h["omega"], h["phase"], h["vx"], h["vz"], h["fx"], h["fz"], h["power"],
                             s.data["peaks"]["force_N"], s.data["peaks"]["power_W"], mask=ok)
    for k, bound in cpfit.BOUNDS.items():
        assert rep[k] <= bound, rep
    # the stored held-out set really spans the 4-D envelope
    rpm = h["omega"] * 30 / np.pi
    assert rpm.min() < -300 and rpm.max() > 300 and np.hypot(h["vx"], h["vz"]).max() > 1.3
    assert np.ptp(np.mod(h["phase"], 2 * np.pi)) > 6.0


def test_bench_surrogate(surrogate):
    b = bench_surrogate(surrogate, repeats=50)
    assert b["n_cp"] == 4 and 0 < b["eval_us"] < 1e5 and 0 < b["eval_jac_us"] < 1e5


# --------------------------------------------------------------------------- command line
def _run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cyclo_ocp.propeller", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


@pytest.mark.parametrize("args", [("bogus",), ("fit", "--map", "/nonexistent/cp_map.npz"),
                                  ("map", "--seed", "x"), ("fit", "--frobnicate")])
def test_cli_bad_input_exits_2(args, tmp_path):
    r = _run(*args, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not any(tmp_path.iterdir()), "bad input must not write anything"


def test_cli_out_is_a_file_exits_2(tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    r = _run("curves", "--out", str(f), cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_shipped_coefficients_reproduce_from_the_shipped_map():
    """The shipped fit is the shipped map's fit: refitting its chosen basis (one candidate,
    so no selection run) gives the same coefficients."""
    _reference()
    if not cpmap.default_map_path().exists():
        pytest.skip("map not shipped")
    old = json.loads(surrogate_path("energy").read_text())
    b, lf = old["basis"], old["fit"]["loss"]
    md = cpmap.load_map()
    # its force: the linear fit of that basis with the energy form's weighting
    new = cpfit.fit_map(md, K_force=b["K_force"], radial=tuple(b["radial_force"]), power_form="direct", K_power=2,
                        weight_floor=old["fit"]["weight_floor"], weight_peak=old["fit"]["weight_peak"])
    for comp in ("gr", "gi"):
        np.testing.assert_allclose(new.data["coefficients"][comp], old["coefficients"][comp],
                                   rtol=1e-8, atol=1e-8)
    # the loss: from the shipped coefficients, the objective on this map reproduces the recorded
    # training error and one more Levenberg-Marquardt step gains next to nothing (a full refit,
    # which the fit command does and which gave these very coefficients, costs minutes)
    train = {f: np.asarray(md["sets"]["train"][f])[np.asarray(md["sets"]["train"]["converged"], bool)]
             for f in ("omega", "phase", "vx", "vz", "fx", "fz", "power")}
    loss = cpfit.fit_loss(new, train, md["provenance"]["peaks"]["power_W"], K_h=lf["K_h"], K_q=lf["K_q"],
                          radial_q=tuple(lf["radial_q"]), floor=lf["floor_fraction_of_peak"],
                          peak_weight=lf["peak_weight"], start=old["loss"]["coefficients"], max_iter=1)
    assert loss["fit"]["last_relative_gain"] < 1e-4
    assert loss["fit"]["train_relative_rms_pct"] == pytest.approx(lf["train_relative_rms_pct"], rel=1e-4)


def test_cli_fit_to_out_dir(tmp_path):
    """``fit --map M --out DIR`` writes the surrogate and summary into DIR, one line, exit 0
    iff the fit meets its bounds, and leaves the shipped file alone (an 800-point subsample
    of the shipped map keeps it quick; the full fit takes about 40 s)."""
    _reference()
    if not cpmap.default_map_path().exists():
        pytest.skip("map not shipped")
    md = cpmap.load_map()
    rng = np.random.default_rng(3)
    small = {"provenance": md["provenance"], "sets": {}}
    for name, st in md["sets"].items():
        n = next(iter(st.values())).shape[0]
        keep = np.sort(rng.choice(n, size=min(n, 800 if name == "train" else 200), replace=False))
        small["sets"][name] = {k: np.asarray(v)[keep] for k, v in st.items()}
    small_map = cpmap.save_map(small, tmp_path / "small_map.npz")
    shipped = default_surrogate_path().read_bytes()
    out = tmp_path / "fit"
    r = _run("fit", "--map", str(small_map), "--out", str(out), "--quiet", cwd=tmp_path)
    summ = json.loads((out / "summary.json").read_text())
    for key in ("status", "command", "wall_time_s", "version"):
        assert key in summ
    assert summ["command"] == "fit"
    # exit 0 iff the fit meets its bounds (accuracy itself is tested above)
    assert r.returncode == (0 if summ["status"] == "done" else 1), r.stderr
    assert len((r.stdout + r.stderr).strip().splitlines()) == 1
    assert json.loads((out / "cp_surrogate.json").read_text())["coefficients"]["gi"]
    assert default_surrogate_path().read_bytes() == shipped


def test_reference_hash_covers_the_model_only():
    _reference()
    names = {p.name for p in cpmap.reference_source_files()}
    assert {"reference.py", "rotor.py", "inflow.py", "aero.py", "kinematics.py", "rotors.yaml"} <= names
    assert not names & {"surrogate.py", "fit.py", "map.py", "__main__.py", "curves.py",
                        "cp_map.npz", "cp_surrogate.json"}


def test_reference_hash_ignores_docstrings_and_where_code_lives(tmp_path, monkeypatch):
    """Rewording a docstring or moving a definition between reference files keeps the map
    current; changing a number does not."""
    import shutil

    from cyclo_ocp.propeller import map as m

    root = tmp_path / "cyclo_ocp"
    shutil.copytree(m._PKG_ROOT, root, ignore=shutil.ignore_patterns("*.npz", "__pycache__"))
    monkeypatch.setattr(m, "_PKG_ROOT", root)
    monkeypatch.setattr(m, "_DATA_DIR", root / "data" / "propeller")
    base, _ = m.reference_hash()
    inflow = root / "propeller" / "inflow.py"
    text = inflow.read_text()
    inflow.write_text(text.replace('"""Momentum balance', '"""Reworded: momentum balance', 1) + "\n# a comment\n")
    assert m.reference_hash()[0] == base
    # move recirculation_weight from inflow.py into rotor.py
    start = text.index("def recirculation_weight(")
    end = text.index("\ndef ", start + 1)
    inflow.write_text(text[:start] + text[end + 1:])
    rotor = root / "propeller" / "rotor.py"
    rotor.write_text(rotor.read_text() + "\n\n" + text[start:end] + "\n")
    assert m.reference_hash()[0] == base
    inflow.write_text(text.replace("_TINY = 1.0e-12", "_TINY = 1.0e-11"))
    rotor.write_text((m._PKG_ROOT / "propeller" / "rotor.py").read_text())
    assert m.reference_hash()[0] != base


def test_shipped_surrogate_draws_no_power_at_zero_rpm_at_any_inflow():
    """Shaft power is torque x omega: a stopped rotor draws none, whatever the flow (by the
    basis: every power term carries the blade speed), and nothing at all at rest."""
    from cyclo_ocp.propeller.surrogate import load_surrogate

    sur = load_surrogate()
    rng = np.random.default_rng(7)
    n = 2000
    vx, vz, ph = rng.uniform(-2.0, 2.0, n), rng.uniform(-2.0, 2.0, n), rng.uniform(0, 2 * np.pi, n)
    fx, fz, p = sur.numpy_eval(np.zeros(n), ph, vx, vz)
    assert np.all(p == 0.0)
    fx0, fz0, p0 = sur.numpy_eval(np.zeros(1), ph[:1], np.zeros(1), np.zeros(1))
    assert fx0[0] == 0.0 and fz0[0] == 0.0 and p0[0] == 0.0
    # direct form: every power term carries n_u; energy form: L = D0 at n_u = 0 (P = F.U + D0 = 0)
    assert all(t[0] >= 1 for t in sur.terms["p"]) and (sur.power_form == "direct" or not sur.terms["p"])
