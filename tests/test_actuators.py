"""Actuator components: fins, screw propeller and the cycloidal-propeller slot."""

import math

import casadi as ca
import numpy as np
import pytest

from cyclo_ocp.units import RPM
from cyclo_ocp.vehicle.model import build_model, get_model
from cyclo_ocp.physics import screw as screw_mod
from cyclo_ocp.physics.fins import lift_coefficient, lift_slope
from cyclo_ocp.vehicle.config import load_vehicle_config


def test_lift_slope_seed_eq12():
    assert lift_slope(2.0) == pytest.approx(2 * math.pi / (1 + math.pi / 2))


def test_lift_curve_linear_then_stalls():
    cla, a_s = lift_slope(2.0), math.radians(25)
    small = float(lift_coefficient(math.radians(2), cla, a_s))
    assert small == pytest.approx(cla * math.radians(2), rel=2e-3)
    cl = [float(lift_coefficient(math.radians(a), cla, a_s)) for a in range(0, 91)]
    peak = int(np.argmax(cl))
    assert 20 <= peak <= 30          # maximum near the stall angle
    assert cl[90] == pytest.approx(0.0, abs=1e-9)


def test_fins_carry_part_of_the_table2_drag():
    """Hull + planes at 1.5 m/s give exactly the drag of Cd = 0.0143 on 8.5 m^2."""
    m = get_model("explorer_sp")
    x = np.zeros(12)
    x[6] = 1.5
    hull, fins, _ = m.hydro(x, np.zeros(m.nu), [0, 0, 0])
    drag = -(float(hull[0]) + float(fins[0]))
    # rel 1e-4: the smoothed |u| = sqrt(u^2 + eps^2) adds (eps/u)^2 / 2 = 2e-5
    assert drag == pytest.approx(0.5 * 1025 * 0.0143 * 8.5 * 1.5**2, rel=1e-4)
    assert 135 < drag < 145


def test_screw_open_water_efficiency_in_table2_range():
    s = get_model("explorer_sp").screw
    for J in (0.6, 0.65, 0.7):
        _, _, eta = screw_mod.open_water(J, s)
        assert 0.78 < eta < 0.81


def test_straight_run_rpm_and_power_plausible():
    from cyclo_ocp.vehicle.trim import solve_trim

    m = get_model("explorer_sp")
    tr = solve_trim(m, 1.5, ["screw", "elevator", "rudder"], np.zeros(m.nu), (0, 0, 3))
    assert tr.success
    rpm = tr.u[m.channel_index("screw")] / RPM
    n = rpm / 60
    J = (1 - m.screw.wake_fraction) * 1.5 / (n * m.screw.diameter)
    assert 0.6 <= J <= 0.7
    _, power = m.loads(tr.x, tr.u, [0, 0, 0])
    # effective power 140 N x 1.5 m/s over eta_0 0.8 and hull efficiency (1-t)/(1-w)
    assert 200 < float(power) < 300


def _fake_map(calls):
    def fmap(omega, phase, vx, vz):
        calls.append((omega, phase, vx, vz))
        return 2.0 * omega + 10.0 * vx, 3.0 * omega * ca.sin(phase) + 5.0 * vz, 0.5 * omega**2
    return fmap


def test_cp_slot_positions_moments_and_power():
    cfg = load_vehicle_config("explorer_cp")
    model = build_model(cfg, force_map=_fake_map([]))
    x = np.zeros(12)
    x[6:12] = [0.3, 0.1, -0.2, 0.05, -0.1, 0.2]
    speeds = np.array([10.0, 12.0, 14.0, 16.0])
    phases = np.array([0.1, 1.0, 2.0, 3.0])
    u = np.zeros(model.nu)
    for k, cp in enumerate(model.cps):
        u[model.channel_index(f"{cp.name}_speed")] = speeds[k]
        u[model.channel_index(f"{cp.name}_phase")] = phases[k]
    _, _, tau = model.hydro(x, u, [0, 0, 0])
    _, power = model.loads(x, u, [0, 0, 0])
    nu_lin, omega_b = x[6:9], x[9:12]
    F_tot, M_tot, P_tot = np.zeros(3), np.zeros(3), 0.0
    for k, cp in enumerate(model.cps):
        r = np.array(cp.position)
        v_hub = nu_lin + np.cross(omega_b, r)
        om = cp.spin * speeds[k]
        F = np.array([2 * om - 10 * v_hub[0], 0.0, 3 * om * math.sin(phases[k]) - 5 * v_hub[2]])
        P = 0.5 * om**2
        Q = P * om / (om**2 + 0.25)
        F_tot += F
        M_tot += np.cross(r, F) + np.array([0, -Q, 0])
        P_tot += P
    # the stopped screw (channel zero) still drags a little through its smoothed |n|
    from cyclo_ocp.vehicle.model import SCREW_EPS_REV
    tau_screw, _ = screw_mod.screw_load(ca.DM(x[6:12]), 0.0, model.screw, 1025.0, SCREW_EPS_REV)
    expected = np.concatenate([F_tot, M_tot]) + np.array(tau_screw).ravel()
    assert np.allclose(np.array(tau).ravel(), expected, atol=1e-9)
    assert float(np.sum(np.array(power))) == pytest.approx(P_tot)
    assert model.power_names == ["screw", "cp1", "cp2", "cp3", "cp4"]


def test_cp_layout_matches_the_paper():
    cps = {c.name: c for c in load_vehicle_config("explorer_cp").cps}
    assert cps["cp1"].position_m[0] > 0 > cps["cp1"].position_m[1]   # front-port
    assert cps["cp2"].position_m[0] > 0 and cps["cp2"].position_m[1] > 0
    assert cps["cp3"].position_m[0] < 0 and cps["cp3"].position_m[1] < 0
    assert cps["cp4"].position_m[0] < 0 < cps["cp4"].position_m[1]   # aft-starboard
    assert all(abs(abs(c.position_m[0]) - 1.0) < 1e-12 and c.position_m[2] == 0 for c in cps.values())
    assert cps["cp1"].spin == cps["cp4"].spin == -cps["cp2"].spin == -cps["cp3"].spin


def test_every_coefficient_names_its_source():
    import yaml
    from cyclo_ocp.vehicle.config import VEHICLE_DIR

    def walk(node, path=""):
        if isinstance(node, dict):
            if "value" in node:
                assert node.get("source"), path
                if "calibration" in node["source"]:
                    assert any(w in node["source"] for w in ("Table", "Fig")), path
            for k, v in node.items():
                walk(v, f"{path}.{k}")
    for f in VEHICLE_DIR.glob("*.yaml"):
        walk(yaml.safe_load(f.read_text()), f.name)
