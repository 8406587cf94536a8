"""The mathematics of the vehicle model: inertia, Coriolis, hydrostatics, energy, symmetry."""

import math

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cyclo_ocp.units import DEG, RPM
from cyclo_ocp.vehicle.model import build_model, get_model
from cyclo_ocp.physics.added_mass import lamb_k_factors
from cyclo_ocp.physics.frames import rotation_body_to_ned
from cyclo_ocp.physics.hydrostatics import hydrostatic_potential, restoring_forces
from cyclo_ocp.physics.rigid_body import coriolis_from_mass
from cyclo_ocp.sim.integrate import simulate
from cyclo_ocp.vehicle.config import load_vehicle_config

angles = st.floats(-math.pi, math.pi)
speeds = st.floats(-3.0, 3.0)


def test_lamb_k_factors_match_reference_values():
    k1, k2, kr = lamb_k_factors(4.5, 0.69)
    assert k1 == pytest.approx(0.040, abs=1.5e-3)
    assert k2 == pytest.approx(0.926, abs=1.5e-3)
    assert kr == pytest.approx(0.787, abs=1.5e-3)


def test_k_factors_tend_to_sphere_and_slender_limits():
    # a near-sphere has k1 = k2 = 0.5 (Lamb); a very slender body k1 -> 0, k2 -> 1
    k1, k2, _ = lamb_k_factors(1.0, 0.999)
    assert k1 == pytest.approx(0.5, abs=2e-3) and k2 == pytest.approx(0.5, abs=2e-3)
    k1, k2, _ = lamb_k_factors(100.0, 1.0)
    assert k1 < 0.002 and k2 > 0.99


@given(st.lists(speeds, min_size=6, max_size=6))
@settings(max_examples=40, deadline=None)
def test_coriolis_is_skew_symmetric(nu):
    m = get_model("explorer_sp")
    for M in (m.rigid_body_mass, m.added_mass):
        C = np.array(ca.DM(coriolis_from_mass(ca.DM(M), ca.DM(nu))))
        assert np.allclose(C, -C.T, atol=1e-9)
        assert abs(np.asarray(nu) @ C @ np.asarray(nu)) < 1e-8


def test_mass_matrix_symmetric_positive_definite():
    m = get_model("explorer_sp")
    assert np.allclose(m.mass_matrix, m.mass_matrix.T)
    assert np.all(np.linalg.eigvalsh(m.mass_matrix) > 0)


@given(angles, st.floats(-1.5, 1.5), angles)
@settings(max_examples=60, deadline=None)
def test_rotation_is_orthonormal(phi, theta, psi):
    R = np.array(ca.DM(rotation_body_to_ned(phi, theta, psi)))
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def test_restoring_forces_are_the_gradient_of_the_potential():
    """dV/dt along any motion equals g(eta)^T nu (so the hydrostatics conserve energy)."""
    W, B, r_g = 14000.0, 14100.0, (0.01, -0.02, 0.05)
    eta = ca.SX.sym("eta", 6)
    nu = ca.SX.sym("nu", 6)
    from cyclo_ocp.physics.frames import eta_dot

    V = hydrostatic_potential(eta, W, B, r_g)
    dV = ca.jtimes(V, eta, eta_dot(eta, nu))
    gnu = ca.dot(restoring_forces(eta, W, B, r_g), nu)
    f = ca.Function("f", [eta, nu], [dV - gnu])
    rng = np.random.default_rng(1)
    for _ in range(20):
        e = rng.uniform(-1, 1, 6)
        assert abs(float(f(e, rng.uniform(-2, 2, 6)))) < 1e-8


def _passive_run(model, x0, duration=60.0):
    return simulate(model, x0, lambda t: np.zeros((model.nu, np.size(t))), duration, 0.05, "cvodes")


def test_kinetic_energy_never_rises_without_actuation():
    """Neutral buoyancy, CG at the CB: nothing feeds energy in, drag and fins only take it out."""
    cfg = load_vehicle_config("explorer_sp", {"mass.cg_m": [0.0, 0.0, 0.0]}, neutral_buoyancy=True)
    model = build_model(cfg)
    x0 = np.array([0, 0, 5, 0.2, -0.1, 0.3, 1.2, 0.4, -0.3, 0.2, 0.1, -0.15])
    tr = _passive_run(model, x0)
    assert tr.ok
    ek = np.array([model.kinetic_energy(x) for x in tr.x])
    assert ek[-1] < 0.5 * ek[0]
    assert np.all(np.diff(ek) <= 1e-9 * ek[0])


def test_mechanical_energy_never_rises_with_hydrostatic_restoring():
    """With the CG below the CB the hydrostatics trade energy with motion: E_k + V never rises."""
    model = get_model("explorer_sp", neutral_buoyancy=True)
    x0 = np.array([0, 0, 5, 0.4, 0.3, 0.0, 0.8, -0.2, 0.1, 0.3, -0.1, 0.2])
    tr = _passive_run(model, x0)
    e = np.array([model.kinetic_energy(x) + model.potential_energy(x) for x in tr.x])
    assert np.all(np.diff(e) <= 1e-9 * abs(e[0]) + 1e-9)


def _turn(model, rudder_deg, integrator="rk4", duration=120.0):
    x0 = np.zeros(12)
    x0[2], x0[6] = 5.0, 1.5
    u = model.control_vector(screw=170 * RPM, rudder=rudder_deg * DEG)
    return simulate(model, x0, lambda t: np.tile(u[:, None], (1, np.size(t))), duration, 0.05, integrator)


def test_port_turn_mirrors_starboard_turn():
    """With the propeller's reaction torque removed the model is port-starboard symmetric."""
    model = get_model("explorer_sp", (("screw.torque_factor", 0.0),), neutral_buoyancy=True)
    stbd, port = _turn(model, 7.0), _turn(model, -7.0)
    mirror = np.array([1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1])
    assert np.abs(stbd.x[-1, 5]) > 5.0  # it really turned (more than 280 deg)
    assert np.allclose(stbd.x * mirror, port.x, atol=1e-9)


def test_integrators_agree():
    model = get_model("explorer_sp")
    a, b = _turn(model, 6.0, "rk4", 100.0), _turn(model, 6.0, "cvodes", 100.0)
    assert np.max(np.abs(a.x[:, :3] - b.x[:, :3])) < 1e-3
    assert np.max(np.abs(a.x[:, 3:6] - b.x[:, 3:6])) < 1e-5
