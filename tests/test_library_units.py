"""Direct tests of the small library pieces: manoeuvre metrics, schedules, the autopilot,
terminal checks, the names table and the calibration."""

import math

import casadi as ca
import numpy as np
import pytest

from cyclo_ocp.names import STATE_KEYS, STATES, state_key_dict
from cyclo_ocp.sim.integrate import Trajectory
from cyclo_ocp.sim.metrics import energy_summary, fit_circle, heave, steady_turn, time_to_heading_change, uturn
from cyclo_ocp.sim.schedule import ScheduleError, build_schedule
from cyclo_ocp.units import DEG, J_PER_WH
from cyclo_ocp.vehicle.autopilot import AutopilotSettings, depth_autopilot_law
from cyclo_ocp.vehicle.model import get_model


def _traj(t, x, power=None):
    power = np.zeros((len(t), 0)) if power is None else power
    return Trajectory(t, x, np.zeros((len(t), 1)), power, [f"p{i}" for i in range(power.shape[1])])


def _circle(R=20.0, U=1.5, T=200.0, n=2001, drift=0.0):
    t = np.linspace(0, T, n)
    r = U / R
    psi = r * t
    x = np.zeros((n, 12))
    x[:, 0], x[:, 1], x[:, 5] = R * np.sin(psi), R * (1 - np.cos(psi)), psi
    x[:, 6], x[:, 7], x[:, 11] = U * math.cos(drift), U * math.sin(drift), r
    return t, x


# ------------------------------------------------------------------ metrics
def test_fit_circle_recovers_centre_and_radius():
    th = np.linspace(0, 2, 50)
    xc, yc, R = fit_circle(3 + 7 * np.cos(th), -2 + 7 * np.sin(th))
    assert (xc, yc, R) == pytest.approx((3, -2, 7), abs=1e-9)


def test_steady_turn_accepts_a_circle_and_rejects_a_spiral():
    t, x = _circle()
    assert steady_turn(t, x)[0]
    x2 = x.copy()
    x2[:, 11] *= np.linspace(0.5, 1.0, len(t))   # yaw rate still growing
    ok, why = steady_turn(t, x2)
    assert not ok and "yaw rate" in why


def test_time_to_heading_change_interpolates():
    t = np.array([0.0, 1.0, 2.0])
    x = np.zeros((3, 12))
    x[:, 5] = np.radians([0.0, 100.0, 200.0])
    assert time_to_heading_change(_traj(t, x), 180.0) == pytest.approx(1.8)
    assert time_to_heading_change(_traj(t, x), 250.0) is None


def test_uturn_figures_on_a_circle():
    R, U = 10.0, 1.0
    t, x = _circle(R, U, T=math.pi * R / U * 1.2)
    figs = uturn(_traj(t, x), 180.0, 4.0, 0.8)
    assert figs["time_s"] == pytest.approx(math.pi * R / U, rel=1e-3)
    assert figs["advance_m"] == pytest.approx(R, rel=1e-3)
    assert figs["transfer_m"] == pytest.approx(2 * R, rel=1e-3)
    # convex hull of the swept outline: at least the half-disc of radius R
    assert figs["area_m2"] > 0.5 * math.pi * R**2


def test_heave_time_and_energy():
    t = np.linspace(0, 10, 101)
    x = np.zeros((101, 12))
    x[:, 2] = 7.0 + 0.5 * t        # 0.5 m/s down
    P = np.full((101, 2), 100.0)   # two propulsors at 100 W
    figs = heave(_traj(t, x, P), 3.0)
    assert figs["time_s"] == pytest.approx(6.0)
    assert figs["energy_Wh"] == pytest.approx(2 * 100 * 6 / J_PER_WH, rel=1e-9)
    assert energy_summary(_traj(t, x, P))["energy_Wh"] == pytest.approx(2 * 100 * 10 / J_PER_WH)


# ------------------------------------------------------------------ schedules
def test_schedule_constant_and_linear():
    model = get_model("explorer_sp")
    frames = [(0.0, {"rudder_deg": 2.0}), (10.0, {"rudder_deg": 6.0})]
    j = model.channel_index("rudder_deg")
    hold = build_schedule(frames, "constant", model, np.zeros(model.nu))
    ramp = build_schedule(frames, "linear", model, np.zeros(model.nu))
    assert hold(5.0)[j] == pytest.approx(2 * DEG) and hold(10.0)[j] == pytest.approx(6 * DEG)
    assert ramp(5.0)[j] == pytest.approx(4 * DEG) and ramp(20.0)[j] == pytest.approx(6 * DEG)
    assert set(hold.switch_times()) == {0.0, 10.0}


def test_schedule_errors_name_the_key():
    model = get_model("explorer_sp")
    with pytest.raises(ScheduleError) as e:
        build_schedule([(0.0, {"rudder_deg": 95.0})], "constant", model, np.zeros(model.nu))
    assert e.value.key == "controls.schedule.0.rudder_deg" and "limits" in str(e.value)
    with pytest.raises(ScheduleError) as e:
        build_schedule([(1.0, {"screw_rmp": 100})], "constant", model, np.zeros(model.nu))
    assert "did you mean screw_rpm" in str(e.value)


# ------------------------------------------------------------------ autopilot
def test_autopilot_commands_nose_up_when_too_deep_and_saturates():
    s = AutopilotSettings(depth_m=10.0)
    x = ca.DM.zeros(12)
    x[2] = 12.0   # 2 m deeper than the reference
    cmd = float(depth_autopilot_law(x, s, 20 * DEG))
    assert cmd > 0                       # positive elevator pitches the nose up
    x[2] = 1000.0
    x[10] = -100.0
    assert abs(float(depth_autopilot_law(x, s, 20 * DEG))) <= 20 * DEG + 1e-12
    x = ca.DM.zeros(12)
    x[2] = 10.0
    assert float(depth_autopilot_law(x, s, 20 * DEG)) == pytest.approx(0.0, abs=1e-15)


# ------------------------------------------------------------------ terminal checks
def test_terminal_violation_in_units_of_tolerance():
    from cyclo_ocp.spec.schema import OCPSection
    from cyclo_ocp.spec.vehicle_ocp import terminal_violation

    spec = OCPSection(objective="min_time", terminal={"depth_m": {"value": 10.0, "tol": 0.1},
                                                      "heading_deg": {"value": 180.0, "tol": 0.0}})
    xf = np.zeros(12)
    xf[2], xf[5] = 10.15, math.radians(180.5)
    v = terminal_violation(spec, xf, spec.verification)
    # depth: 0.05 m outside the box / 0.05 m tol = 1.0; heading 0.5 deg / 1 deg = 0.5
    assert v == pytest.approx(1.0)


# ------------------------------------------------------------------ names
def test_names_table_is_the_model_order():
    assert [s.symbol for s in STATES] == ["x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    assert STATE_KEYS[2] == "depth_m" and STATES[5].column == "psi_rad"
    d = state_key_dict(np.r_[0, 0, 3, 0, 0, math.pi, np.zeros(6)])
    assert d["depth_m"] == 3 and d["heading_deg"] == pytest.approx(180)


# ------------------------------------------------------------------ calibration
@pytest.mark.slow
def test_calibration_rederives_the_shipped_plane_effectiveness():
    from cyclo_ocp.validation.calibration import fit_deflection_effectiveness
    from cyclo_ocp.vehicle.config import load_vehicle_config

    shipped = load_vehicle_config("explorer_sp").fin_defaults.deflection_effectiveness.value
    assert fit_deflection_effectiveness() == pytest.approx(shipped, abs=0.005)


# ------------------------------------------------------------------ surrogate envelope
def test_hub_inflow_includes_rotation_and_current():
    from cyclo_ocp.sim.envelope import hub_inflow

    x = np.zeros((1, 12))
    x[0, 6], x[0, 11] = 1.0, 0.5           # surge 1 m/s, yaw rate 0.5 rad/s
    # Omega x r with r = (1, 0.56, 0): (-0.5 * 0.56, 0.5 * 1, 0); the rotor plane is body x-z
    assert hub_inflow(x, (1.0, 0.56, 0.0))[0] == pytest.approx(1.0 - 0.28)
    x = np.zeros((1, 12))
    # a 0.3 m/s current from the south (flowing north) seen by a vehicle at rest heading north
    assert hub_inflow(x, (1.0, 0.56, 0.0), current=(0.3, 0.0, 0.0))[0] == pytest.approx(0.3)
    # one current per sample (an MPC run: current plus wave orbital velocity), heading east
    x = np.zeros((2, 12))
    x[:, 5] = np.pi / 2
    per_sample = np.array([[0.0, 0.4, 0.0], [0.0, 0.0, 0.2]])   # along the axis, then vertical
    assert hub_inflow(x, (1.0, 0.56, 0.0), current=per_sample) == pytest.approx([0.4, 0.2])


def test_envelope_flag_set_by_a_run_that_leaves_it():
    from cyclo_ocp.sim.envelope import envelope_report
    from cyclo_ocp.units import RPM

    model = get_model("explorer_cp")
    t = np.linspace(0, 10, 11)
    x = np.zeros((11, 12))
    u = np.zeros((11, model.nu))
    u[:, model.channel_index("cp2_rpm")] = 196 * RPM
    from cyclo_ocp.sim.envelope import surrogate_envelope

    outside = 1.1 * surrogate_envelope()["inflow_max_m_s"]
    for speed, expected in ((0.5, False), (outside, True)):
        x[:, 6] = speed
        tr = Trajectory(t, x, u, np.zeros((11, 0)), [])
        rep = envelope_report(model, tr)
        assert rep["exceeded"] is expected
        assert rep["max_inflow_m_s"] == pytest.approx(speed)
    assert rep["worst"]["inflow_m_s"] == pytest.approx(outside) and rep["worst"]["excess"] > 1.0
    assert envelope_report(get_model("explorer_sp"), tr) is None
