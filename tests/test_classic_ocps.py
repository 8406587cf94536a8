"""The classic problems of examples/classic_ocps.py against their exact or published optima."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cyclo_ocp.ocp import simulate_solution

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "classic_ocps.py"
_spec = importlib.util.spec_from_file_location("classic_ocps", EXAMPLE)
classic = importlib.util.module_from_spec(_spec)
sys.modules.setdefault("classic_ocps", classic)  # dataclasses look their module up by name
_spec.loader.exec_module(classic)


@pytest.mark.parametrize("problem", [classic.bryson_denham, classic.brachistochrone,
                                     classic.double_integrator_speed_limit])
def test_classic_problem_within_1e6_of_its_exact_optimum(problem):
    r = problem()  # the documented settings (the example's defaults)
    assert r.solution.success and r.reference_kind == "exact"
    assert r.error < 1e-6, f"{r.name}: {r.value!r} vs {r.reference!r}"


def test_brachistochrone_reference_is_the_cycloid_through_the_end_point():
    tf, g = classic.brachistochrone_exact(), classic.BRACH_G
    # x = R (phi - sin phi), y = R (1 - cos phi) at phi = omega tf, omega = sqrt(g / R):
    # scan R for the cycloid that passes through (2, 1) at tf
    R = np.linspace(0.3, 3.0, 270001)
    phi = np.sqrt(g / R) * tf
    miss = np.hypot(R * (phi - np.sin(phi)) - classic.BRACH_XF, R * (1 - np.cos(phi)) - classic.BRACH_YF)
    assert miss.min() < 1e-4


def test_brachistochrone_convergence_orders():
    """Piecewise-constant controls: second order; continuous (Bernstein, degree 2) controls
    on Radau 3: the scheme's order 2K - 1 = 5."""
    const = classic.convergence(classic.brachistochrone, [5, 10], controls="constant")
    cont = classic.convergence(classic.brachistochrone, [2, 4], controls="continuous")
    assert 1.8 < const[-1][2] < 2.3
    assert cont[-1][2] > 4.5


def test_goddard_thrust_bounded_and_the_resimulated_rocket_reaches_the_reported_altitude():
    r = classic.goddard(intervals=50)
    sol = r.solution
    assert sol.success and abs(r.value - classic.GODDARD_PUBLISHED) < 1e-5  # published to 6 digits
    sim = simulate_solution(sol, r.ocp, points_per_interval=20)
    assert sim.u.max() <= 3.5 and sim.u.min() >= 0.0  # 3.82 > T_max with interpolating controls
    assert abs(sim.x[-1, 0] - r.value) < 5e-6  # the reported optimum is what the plant reaches
    assert abs(sim.x[-1, 2] - 0.6) < 1e-5


def test_example_runs_and_prints_each_problem_against_its_optimum():
    proc = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    for name in ("Bryson-Denham", "brachistochrone", "min-time double integrator", "Goddard"):
        assert name in proc.stdout
    assert "exact; Solve_Succeeded" in proc.stdout
