"""Many solves: multi-start, sweeps (serial, process pool, Dask), the point cache, bad sweep files.

Everything runs on the cheap fin-steered heave (heave_sp.yaml) on a coarse mesh.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from cyclo_ocp.spec import load_problem, solve_problem
from cyclo_ocp.study import multistart
from cyclo_ocp.study.analysis import crossover, pareto_front
from cyclo_ocp.study.run import run_sweep
from cyclo_ocp.study.sweep_file import load_sweep
from cyclo_ocp.study.table import parquet_available, read_csv
from cyclo_ocp.sweep import entry as sweep_entry

ROOT = Path(__file__).resolve().parents[1]
HEAVE_SP = ROOT / "problems" / "heave_sp.yaml"
COARSE = "ocp.mesh.intervals=12"

# two points side by side: one stopped by the iteration cap after 3 iterations (a failing point), one solved
SMALL_SWEEP = f"""
name: small
base: {HEAVE_SP}
sets: [{COARSE}]
mode: zip
axes:
  - key: ocp.terminal.depth_m.value
    values: [9.0, 10.0]
  - key: ocp.ipopt.max_iter
    values: [3, 500]
plots: [final_time_s, energy_Wh]
"""


@pytest.fixture
def small_sweep(tmp_path):
    f = tmp_path / "small.yaml"
    f.write_text(SMALL_SWEEP)
    return f


def close(a, b, rel=1e-6):
    if a is None or b is None:
        return a is b
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=1e-12)


# ----------------------------------------------------------------------------- multi-start
def test_start_problems_are_seeded_and_perturb_phases_and_time():
    p = load_problem(ROOT / "problems" / "uturn.yaml")
    a = multistart.start_problems(p, 3, seed=1)
    b = multistart.start_problems(p, 3, seed=1)
    c = multistart.start_problems(p, 3, seed=2)
    assert a[0][1] == p  # start 0 is the problem as written
    assert [x[1] for x in a] == [x[1] for x in b]
    assert a[1][1] != c[1][1]
    frame0 = p.controls.schedule[0].values()
    frame1 = a[1][1].controls.schedule[0].values()
    assert frame1["cp1_phase_deg"] != frame0["cp1_phase_deg"]
    assert frame1["cp1_rpm"] <= frame0["cp1_rpm"]
    guesses = [x[1].ocp.final_time_guess_s for x in a]
    assert len(set(guesses)) == 3 and min(guesses) < 20.0 < max(guesses)


def test_multistart_no_worse_than_single_start():
    p = load_problem(HEAVE_SP, [COARSE])
    single = solve_problem(p)
    assert single.ok
    ms = multistart.solve_multistart(p, 2, workers=1)
    s = ms.summary()
    assert ms.best.ok
    assert ms.best.solution.objective <= single.solution.objective * (1 + 1e-9)
    assert close(s["runs"][0]["objective"], single.solution.objective)  # start 0 is the single start
    assert s["starts"] == 2 and 1 <= s["verified"] <= 2
    o = s["objective"]
    assert o["best"] <= o["median"] <= o["worst"]
    assert close(o["best"], ms.best.solution.objective)


def test_solve_command_with_starts_writes_the_spread(tmp_path, monkeypatch):
    from cyclo_ocp.solve import entry as solve_entry

    monkeypatch.setattr(multistart, "default_workers", lambda: 1)  # in this process: keep the test cheap
    out = tmp_path / "out"
    assert solve_entry([str(HEAVE_SP), "--set", COARSE, "--starts", "2", "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    m = summary["multistart"]
    assert m["starts"] == 2 and len(m["runs"]) == 2
    assert close(summary["objective"], m["objective"]["best"])
    assert summary["status"] == "optimal"


# ----------------------------------------------------------------------------- sweeps
def _by_point(run):
    return {r["point"]: r for r in run.rows}


def test_sweep_same_numbers_serially_and_on_a_process_pool(small_sweep):
    _, points = load_sweep(small_sweep)
    serial = _by_point(run_sweep(points, "serial", cache_dir=None, progress=False))
    pool = _by_point(run_sweep(points, "pool", workers=2, cache_dir=None, progress=False))
    assert serial[0]["status"] == pool[0]["status"] == "failed"
    assert serial[1]["status"] == pool[1]["status"] == "optimal"
    for k in ("objective", "final_time_s", "energy_Wh", "figures.advance_m"):
        assert close(serial[1][k], pool[1][k]), k


def test_sweep_same_numbers_on_a_dask_local_cluster(small_sweep):
    distributed = pytest.importorskip("dask.distributed")
    _, points = load_sweep(small_sweep)
    serial = _by_point(run_sweep(points, "serial", cache_dir=None, progress=False))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        dask_run = _by_point(run_sweep(points, "dask", client=client, cache_dir=None, progress=False))
    assert [dask_run[i]["status"] for i in (0, 1)] == ["failed", "optimal"]
    for k in ("objective", "final_time_s", "energy_Wh"):
        assert close(serial[1][k], dask_run[1][k]), k


def test_sweep_command_table_failed_row_and_warm_cache(small_sweep, tmp_path, monkeypatch):
    cache, out1, out2 = tmp_path / "cache", tmp_path / "out1", tmp_path / "out2"
    assert sweep_entry([str(small_sweep), "--serial", "--cache", str(cache), "--out", str(out1), "--quiet"]) == 0
    s1 = json.loads((out1 / "summary.json").read_text())
    assert (s1["points"], s1["computed"], s1["cached"], s1["failed"]) == (2, 2, 0, 1)
    rows = read_csv(out1 / "points.csv")
    assert [r["status"] for r in rows] == ["failed", "optimal"]
    assert "Maximum_Iterations" in rows[0]["message"]
    assert rows[1]["ocp.terminal.depth_m.value"] == "10.0" and rows[1]["ocp.ipopt.max_iter"] == "500"
    assert float(rows[1]["figures.depth_change_m"]) == pytest.approx(3.0, abs=0.01)
    assert (out1 / "final_time_s.png").is_file()
    assert (out1 / "points.parquet").is_file() == parquet_available()

    import cyclo_ocp.study.run as run_mod

    def no_solving(task):
        raise AssertionError("a warm cache should solve nothing")

    monkeypatch.setattr(run_mod, "run_point", no_solving)
    assert sweep_entry([str(small_sweep), "--serial", "--cache", str(cache), "--out", str(out2), "--quiet"]) == 0
    s2 = json.loads((out2 / "summary.json").read_text())
    assert (s2["computed"], s2["cached"]) == (0, 2)
    rows2 = read_csv(out2 / "points.csv")
    assert [r["final_time_s"] for r in rows2] == [r["final_time_s"] for r in rows]


@pytest.mark.parametrize("edit, key", [
    (lambda t: t.replace("axes:", "axs:"), "axs: unknown key; did you mean axes?"),
    (lambda t: t.replace("mode: zip", "mode: diagonal"), "mode:"),
    (lambda t: t.replace("ocp.ipopt.max_iter\n", "ocp.ipopt_opts.max_iter\n"), "axes.1.key: ocp.ipopt_opts.max_iter"),
    (lambda t: t.replace("values: [3, 500]", "values: [3, 500]\n    grid: {start: 1, stop: 2, num: 3}"), "axes.1"),
    (lambda t: t.replace("values: [9.0, 10.0]", "values: [9.0, 10.0, 11.0]"), "zip needs axes of one length"),
    (lambda t: t.replace(f"base: {HEAVE_SP}", "base: nowhere.yaml"), "base: nowhere.yaml: no such file"),
    (lambda t: t.replace("[9.0, 10.0]", "[9.0, -1.0e9]").replace("depth_m.value", "depth_m.tol"),
     "axes.0.key: ocp.terminal.depth_m.tol"),
])
def test_bad_sweep_files_exit_2_naming_the_key(tmp_path, capsys, edit, key):
    f = tmp_path / "bad.yaml"
    f.write_text(edit(SMALL_SWEEP))
    out = tmp_path / "out"
    assert sweep_entry([str(f), "--out", str(out), "--serial"]) == 2
    err = capsys.readouterr().err
    assert key in err, err
    assert not out.exists()


# ----------------------------------------------------------------------------- analysis
def test_crossover_and_pareto_front():
    rows = [{"point": i, "role": "point", "status": "optimal", "base": b, "v": v, "t": t}
            for i, (b, v, t) in enumerate([("cp", 0.1, 20.0), ("cp", 1.0, 20.0), ("cp", 2.0, 21.0),
                                           ("sp", 0.1, 30.0), ("sp", 1.0, 22.0), ("sp", 2.0, 11.0)])]
    rows.append({"point": 6, "role": "point", "status": "failed", "base": "sp", "v": 1.5, "t": None})
    c = crossover(rows, "v", "base", "t")
    assert c["lower_at_start"] == "cp" and c["lower_at_end"] == "sp"
    # d = cp - sp: -2 at 1.0, +10 at 2.0 -> zero at 1.0 + 2/12
    assert c["crossovers"] == [pytest.approx(1.0 + 2.0 / 12.0)]
    assert pareto_front([(1.0, 5.0), (2.0, 3.0), (2.5, 4.0), (3.0, 1.0)]) == [0, 1, 3]
