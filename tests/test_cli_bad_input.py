"""Bad input: one line naming the file and key, exit 2, no traceback, nothing written."""

import math
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from cyclo_ocp.spec.errors import ProblemError
from cyclo_ocp.spec.loading import MAX_BYTES, load_problem

ROOT = Path(__file__).resolve().parent.parent
GOOD = (ROOT / "problems" / "straight_sp_1p5.yaml").read_text()


def _run(args, tmp_path):
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "cyclo_ocp.simulate", *args, "--out", str(out), "--quiet"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=120)
    return proc, out


def _write(tmp_path, text, name="p.yaml", binary=False):
    p = tmp_path / name
    if binary:
        p.write_bytes(text)
    else:
        p.write_text(text)
    return p


CASES = [
    ("unknown key", GOOD + "\nbogus_key: 1\n", [], "bogus_key"),
    ("wrong type", GOOD.replace("duration_s: 120.0", "duration_s: long"), [], "simulation.duration_s"),
    ("missing field", GOOD.replace("vehicle: {name: explorer_sp}\n", ""), [], "vehicle"),
    ("non-positive step", GOOD, ["--set", "simulation.dt_s=0"], "simulation.dt_s"),
    ("negative mass", GOOD, ["--set", "vehicle.overrides.mass.wet_mass_kg=-5"], "vehicle.overrides.mass.wet_mass_kg"),
    ("rudder limit beyond 90", GOOD, ["--set", "vehicle.overrides.controls.rudder_limit_deg=95"],
     "vehicle.overrides.controls.rudder_limit_deg"),
    ("unknown control", GOOD + "controls:\n  schedule:\n    - {t_s: 1.0, rudder_dg: 3}\n", [],
     "controls.schedule.0.rudder_dg"),
    ("control out of limits", GOOD + "controls:\n  schedule:\n    - {t_s: 1.0, rudder_deg: 45}\n", [],
     "controls.schedule.0.rudder_deg"),
    ("unknown vehicle", GOOD.replace("explorer_sp}", "explorer_xx}"), [], "vehicle.name"),
    ("unknown --set key", GOOD, ["--set", "simulation.dtt=0.1"], "simulation.dtt"),
    ("empty file", "   \n", [], "empty"),
    ("not YAML", "a: [1, 2\nb: {", [], "YAML"),
    ("not a mapping", "- 1\n- 2\n", [], "mapping"),
    ("fatrop with structured derivatives", (ROOT / "problems" / "heave_sp.yaml").read_text(),
     ["--set", "ocp.solver=fatrop"], "ocp.solver"),
]


@pytest.mark.parametrize("label,text,extra,needle", CASES, ids=[c[0] for c in CASES])
def test_bad_problem_is_one_line_exit_2(tmp_path, label, text, extra, needle):
    p = _write(tmp_path, text)
    proc, out = _run([str(p), *extra], tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    assert str(p) in lines[0] or "--set" in lines[0]
    assert needle in lines[0]
    assert not out.exists()
    assert not any(tmp_path.glob(".out.*"))


def test_binary_file(tmp_path):
    p = _write(tmp_path, b"\x89PNG\r\n\x1a\n\x00\x00\x00", "bin.yaml", binary=True)
    proc, out = _run([str(p)], tmp_path)
    assert proc.returncode == 2 and "binary" in proc.stderr and len(proc.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_missing_path(tmp_path):
    proc, out = _run([str(tmp_path / "nope.yaml")], tmp_path)
    assert proc.returncode == 2 and "no such file" in proc.stderr and "nope.yaml" in proc.stderr
    assert not out.exists()


def test_good_problem_writes_outputs(tmp_path):
    p = _write(tmp_path, GOOD.replace("duration_s: 120.0", "duration_s: 20.0"))
    proc, out = _run([str(p), "--set", "simulation.integrator=rk4"], tmp_path)
    assert proc.returncode == 0, proc.stderr
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "done" and s["problem"] == str(p) and "wall_time_s" in s and s["version"]
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t_s", "x_m", "y_m", "z_m"] and "power_screw_W" in header and "rudder_rad" in header
    assert (out / "plan.png").stat().st_size > 1000


def test_diverging_simulation_exits_1_and_marks_failed(tmp_path):
    # a 1 mm time step is fine, a 20 s RK4 step on this stiff-ish model blows up
    p = _write(tmp_path, GOOD.replace("dt_s: 0.1, integrator: cvodes", "dt_s: 9.0, integrator: rk4")
               .replace("duration_s: 120.0", "duration_s: 900.0"))
    proc, out = _run([str(p)], tmp_path)
    import json

    assert proc.returncode == 1, proc.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"


# ---- hostile and absurd files, read in-process through load_problem (issue 21) ----------

HEAVE_SP = "".join(x for x in (ROOT / "problems" / "heave_sp.yaml").read_text().splitlines(True)
                   if not x.startswith("paper:"))  # the tests append their own paper sections
STATION = (ROOT / "problems" / "station_keeping.yaml").read_text()


def _refused(path, sets=(), limit_s=1.0) -> list[str]:
    """Load, expect a ProblemError within ``limit_s``; its lines."""
    t0 = time.perf_counter()
    with pytest.raises(ProblemError) as info:
        load_problem(path, list(sets))
    assert time.perf_counter() - t0 < limit_s
    lines = info.value.lines()
    assert all("\n" not in x for x in lines)
    return lines


def _alias_bomb(levels=9):
    rows = ["a0: &a0 [" + ", ".join(["x"] * 9) + "]"]
    rows += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels + 1)]
    return "paper:\n" + "".join(f"  {r}\n" for r in rows)


HOSTILE_FILES = [
    ("alias bomb", HEAVE_SP + _alias_bomb(), "aliases expand"),
    ("alias loop", HEAVE_SP + "paper: &a [1, *a]\n", "refers to its own parent"),
    ("deep nesting", HEAVE_SP + "paper: " + "[" * 20000 + "]" * 20000 + "\n", "nested deeper than"),
    ("NaN in the file", HEAVE_SP.replace("position_m: [0.0, 0.0, 7.0]", "position_m: [0.0, 0.0, .nan]"),
     "initial.position_m.2: .nan is not a finite number (line"),
    ("inf in a paper section", HEAVE_SP + "paper: {time_s: -.inf}\n", "paper.time_s: -.inf is not a finite number"),
    ("binary tag", HEAVE_SP + "paper: {blob: !!binary aGVsbG8=}\n", "!!binary is not allowed"),
]


@pytest.mark.parametrize("label,text,needle", HOSTILE_FILES, ids=[c[0] for c in HOSTILE_FILES])
def test_hostile_yaml_refused_fast(tmp_path, label, text, needle):
    assert "position_m: [0.0, 0.0, 7.0]" in HEAVE_SP
    p = _write(tmp_path, text)
    lines = _refused(p)
    assert len(lines) == 1 and lines[0].startswith(str(p)) and needle in lines[0], lines


def test_duplicate_key_names_both_lines(tmp_path):
    p = _write(tmp_path, HEAVE_SP + "ocp:\n  objective: min_energy\n")
    first = 1 + HEAVE_SP.splitlines().index("ocp:")
    (line,) = _refused(p)
    assert f"{p}: ocp: duplicate key (lines {first} and {len(HEAVE_SP.splitlines()) + 1})" in line


def test_oversized_file_refused_before_reading(tmp_path):
    p = _write(tmp_path, HEAVE_SP + "paper:\n" + "".join(f"  k{i}: {i}\n" for i in range(MAX_BYTES // 8)))
    (line,) = _refused(p, limit_s=0.2)
    assert "limit of a problem file" in line


def test_symlink_loop_and_dangling_link(tmp_path):
    (tmp_path / "a.yaml").symlink_to(tmp_path / "b.yaml")
    (tmp_path / "b.yaml").symlink_to(tmp_path / "a.yaml")
    (tmp_path / "c.yaml").symlink_to(tmp_path / "gone.yaml")
    assert _refused(tmp_path / "a.yaml") == [f"{tmp_path / 'a.yaml'}: symlink loop"]
    assert _refused(tmp_path / "c.yaml") == [f"{tmp_path / 'c.yaml'}: dangling symlink"]


BAD_VALUES = [  # (problem text, --set, key, words of the message)
    (HEAVE_SP, "ocp.terminal.depth_m.value=nan", "ocp.terminal.depth_m.value", "not a finite number"),
    (HEAVE_SP, "ocp.terminal.depth_m.value=.nan", "ocp.terminal.depth_m.value", "not a finite number"),
    (HEAVE_SP, "initial.position_m=[0, 0, .inf]", "initial.position_m.2", "not a finite number"),
    (HEAVE_SP, "environment.current_m_s=[nan, 0, 0]", "environment.current_m_s.0", "not a finite number"),
    (STATION, "mpc.hold_position_m=[0, 0, nan]", "mpc.hold_position_m.2", "not a finite number"),
    (HEAVE_SP, "simulation.duration_s=nan", "simulation.duration_s", "not a finite number"),
    (HEAVE_SP, "controls.schedule.0.rudder_deg=.nan", "controls.schedule.0.rudder_deg", "not a finite number"),
    (HEAVE_SP, "ocp.ipopt.bogus_option=1", "ocp.ipopt.bogus_option", "unknown IPOPT option"),
    (HEAVE_SP, "ocp.ipopt.mu_stratgy=adaptive", "ocp.ipopt.mu_stratgy", "did you mean mu_strategy?"),
    (HEAVE_SP, "ocp.ipopt.max_iter=-1", "ocp.ipopt.max_iter", "-1 is out of range: IPOPT needs 0 <= value"),
    (HEAVE_SP, "ocp.ipopt.mu_strategy=adaptiv", "ocp.ipopt.mu_strategy", "expected one of monotone, adaptive"),
    (HEAVE_SP, "ocp.terminal.u_m_s.value=4", "ocp.terminal.u_m_s", "beyond the vehicle's 2.5 m/s"),
    (HEAVE_SP, "environment.current_m_s=[50, 0, 0]", "environment.current_m_s", "beyond the 2.5 m/s"),
    (HEAVE_SP, "initial.velocity_m_s=[0, 4, 0]", "initial.velocity_m_s", "beyond the 2.5 m/s"),
    (HEAVE_SP, "initial.position_m=[0, 0, -2]", "initial.position_m", "above the surface"),
    (HEAVE_SP, "ocp.mesh.intervals=2000", "ocp.mesh.intervals", "less than or equal to 400"),
    (STATION, "mpc.duration_s=3600", "mpc.duration_s", "less than or equal to 300"),
    (STATION, "mpc.heading_sector_deg=[0, 360]", "mpc.heading_sector_deg", "leaves a single heading"),
    (STATION, "mpc.heading_sector_deg=[10, 400]", "mpc.heading_sector_deg", "within -360..360 deg"),
    (HEAVE_SP, "simulation.dt_s=1e-05", "simulation", "more than 100000"),
    (HEAVE_SP, "initial.position_m=[0, 5]", "initial.position_m", "needs 3 elements, got 2"),
    (HEAVE_SP, "vehicle.overrides.hull.length_m=long", "vehicle.overrides.hull.length_m",
     "expected a number or a list, got str 'long'"),
    (HEAVE_SP, "vehicle.overrides.hull.length_m=[1, x]", "vehicle.overrides.hull.length_m.1", "valid number"),
    (HEAVE_SP, "ocp.terminal.depth_m=3", "ocp.terminal.depth_m", "expected a mapping of keys, got int 3"),
]


@pytest.mark.parametrize("text,override,key,words", BAD_VALUES, ids=[c[1] for c in BAD_VALUES])
def test_bad_value_is_one_line_naming_the_key(tmp_path, text, override, key, words):
    p = _write(tmp_path, text)
    (line,) = _refused(p, [override])
    assert line.startswith((f"{p}: {key}: ", f"--set: {key}: ")), line
    assert words in line, line
    assert ".float" not in line and "list[" not in line and "Value error" not in line


def test_non_finite_numbers_refused_by_the_schema_itself():
    from pydantic import ValidationError

    from cyclo_ocp.spec.schema import Problem

    data = yaml.safe_load(HEAVE_SP)
    data["ocp"]["terminal"]["depth_m"]["value"] = math.nan
    with pytest.raises(ValidationError, match="finite"):
        Problem.model_validate(data)


def test_current_limit_is_the_surrogate_envelope():
    from cyclo_ocp.sim.envelope import surrogate_envelope
    from cyclo_ocp.spec.schema import MAX_SPEED_M_S

    assert MAX_SPEED_M_S == surrogate_envelope()["inflow_max_m_s"]


def test_ipopt_list_knows_every_option_the_transcription_sets():
    from cyclo_ocp.ocp.transcription import DirectCollocation
    from cyclo_ocp.spec.ipopt_options import known_options, option_issue

    opts = DirectCollocation(intervals=4).ipopt_dict(warm=True)
    names = [k.split(".", 1)[1] for k in opts if k.startswith("ipopt.")]
    assert len(names) > 10 and all(option_issue(n, opts["ipopt." + n]) is None for n in names)
    assert "mu_strategy" in known_options() and option_issue("tol", 0) is not None


def test_guess_file_of_another_layout_is_refused():
    from types import SimpleNamespace

    import numpy as np

    from cyclo_ocp.ocp.solution import Solution
    from cyclo_ocp.spec.solve import check_guess_layout

    n, nx, nu = 3, 12, 4
    sol = Solution("Solve_Succeeded", True, 1.0, 5.0, 3, 0.1, 0.0, "radau", 1, np.full(n, 1 / n), "constant",
                   np.linspace(0, 5, n + 1), np.zeros((n + 1, nx)), np.zeros((n, 1)), np.zeros((n, 1, nx)),
                   np.zeros((n, nu)), np.zeros(n), np.zeros((n, 2, nx)),
                   control_names=["rudder_deg", "elevator_deg", "dive_plane_deg", "screw_rpm"])
    same = SimpleNamespace(nx=nx, nu=nu, control_names=sol.control_names)
    check_guess_layout(sol, same, "p.yaml", "g.json")  # same layout: accepted
    cp = SimpleNamespace(nx=nx, nu=11, control_names=["rudder_deg", "cp1_rpm"])
    with pytest.raises(ProblemError) as info:
        check_guess_layout(sol, cp, "p.yaml", "g.json")
    (line,) = info.value.lines()
    assert line.startswith("p.yaml: ocp.guess_file: g.json has 12 states and controls rudder_deg")


def test_every_shipped_problem_and_sweep_still_loads():
    from cyclo_ocp.study.sweep_file import load_sweep

    for p in sorted((ROOT / "problems").glob("*.yaml")):
        load_problem(p)
    for p in sorted((ROOT / "problems" / "sweeps").glob("*.yaml")):
        load_sweep(p)


def test_unknown_surrogate_in_the_environment_is_bad_input(monkeypatch, tmp_path):
    """CYCLO_OCP_CP_SURROGATE names a power form or a file; anything else is one line naming it."""
    from cyclo_ocp.propeller import surrogate

    monkeypatch.setenv(surrogate.SURROGATE_ENV, str(tmp_path / "missing.json"))
    with pytest.raises(ProblemError) as info:
        surrogate.default_surrogate_path()
    (line,) = info.value.lines()
    assert line.startswith(f"environment: {surrogate.SURROGATE_ENV}: ") and "missing.json" in line, line
    monkeypatch.setenv(surrogate.SURROGATE_ENV, "direct")
    assert surrogate.default_surrogate_path().name == "cp_surrogate.json"
