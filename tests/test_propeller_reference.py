"""Tests of the cycloidal-propeller reference model (cyclo_ocp.propeller.reference).

Symmetries are checked to the convergence tolerance of the streamtube solution;
validation numbers against the bands stated in docs/propeller_reference.md.
"""

import numpy as np
import pytest

from cyclo_ocp.propeller import aero, kinematics
from cyclo_ocp.propeller.inflow import _half_tube_speed, mass_flow_speed, recirculation_weight
from cyclo_ocp.propeller.performance import (phase_for_direction, rpm_to_omega, thrust_coefficients,
                                             tilt_in_rotation_sense_deg)
from cyclo_ocp.propeller.reference import evaluate, evaluate_many, load_rotor


@pytest.fixture(scope="module")
def uuv():
    return load_rotor("uuv")


def _random_points(n, seed, vmax=1.5, rpm_max=350.0):
    rng = np.random.default_rng(seed)
    omega = rpm_to_omega(rng.uniform(60.0, rpm_max, n) * rng.choice([-1.0, 1.0], n))
    phase = rng.uniform(0.0, 2.0 * np.pi, n)
    v = rng.uniform(0.0, vmax, n) * np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, n))
    return omega, phase, v


def _converged_mask(*results):
    mask = np.ones_like(results[0]["converged"], dtype=bool)
    for r in results:
        mask &= r["converged"]
    return mask


# ------------------------------------------------------------------- data, API
@pytest.mark.parametrize("name", ["uuv", "tamu_baseline", "wind_tunnel_rig", "benedict_4blade", "benedict_3blade"])
def test_load_rotor_si_and_sources(name):
    r = load_rotor(name)
    assert 0.05 < r.radius < 0.2 and 0.01 < r.chord < 0.06 and r.n_blades in (3, 4)
    assert r.rho in (1.225, 1025.0)
    assert all(isinstance(v, str) and v for v in r.sources.values())
    assert r.replace(rho=1000.0).rho == 1000.0


def test_table5_geometry_and_eq12(uuv):
    assert uuv.radius == pytest.approx(7 * 0.0254) and uuv.span == pytest.approx(7 * 0.0254)
    assert uuv.chord == pytest.approx(2 * 0.0254)
    assert uuv.cl_alpha == pytest.approx(2 * np.pi / (1 + 2 * np.pi / 7.0))
    assert np.degrees([uuv.amp_first, uuv.amp_second]) == pytest.approx([45.0, 35.0])


def test_result_object_histories(uuv):
    res = evaluate(uuv, rpm_to_omega(196.0), np.radians(96.0), (-1.5, 0.0))
    n = uuv.n_azimuth
    assert res.force.shape == (2,) and res.converged and res.iterations > 0
    assert res.induced_velocity.shape == (n, 2) and res.blade_force.shape == (n, 2)
    assert np.all(np.diff(res.zeta) > 0)
    # the mean of the per-blade histories times the blade count is the rotor force
    assert np.allclose(uuv.n_blades * res.blade_force.mean(axis=0), res.force)
    assert res.power == pytest.approx(res.torque * rpm_to_omega(196.0))
    many = evaluate_many(uuv, rpm_to_omega(196.0), np.radians(96.0), -1.5, 0.0)
    assert float(many["fx"]) == pytest.approx(res.force[0]) and float(many["power"]) == pytest.approx(res.power)


# ---------------------------------------------------------------- kinematics
def test_eq2_amplitude_factor_and_feathering():
    e = 0.48
    zeta = np.linspace(0, 2 * np.pi, 2001)
    theta, _ = kinematics.pitch_schedule(zeta, "cycloidal", np.radians(45), np.radians(35), e)
    assert np.degrees(theta.max()) == pytest.approx(45.0, abs=0.01)
    assert np.degrees(theta.min()) == pytest.approx(-35.0, abs=0.01)
    assert np.degrees(np.arcsin(e)) == pytest.approx(28.69, abs=0.01)      # Eq. 2 alone
    # with a = 1 and lambda = e the blades are feathered at the pivot (zero geometric AoA)
    amp = np.arcsin(e)
    for spin in (1.0, -1.0):
        gamma = 0.7
        phi = np.linspace(0, 2 * np.pi, 37)[:-1]
        z = kinematics.schedule_azimuth(phi, gamma, spin)
        th, dth = kinematics.pitch_schedule(z, "cycloidal", amp, amp, e)
        omega, radius = spin * 10.0, 0.2
        _, vel, e_le, n_hat = kinematics.chord_point_kinematics(phi, th, abs(omega) * dth, omega, radius, 0.0)
        v_inf = -e * abs(omega) * radius * kinematics.ideal_force_direction(gamma)
        w = v_inf - vel
        assert np.allclose((w * np.conj(n_hat)).real, 0.0, atol=1e-12)


def test_virtual_camber_is_three_quarter_chord_angle():
    """Zero pitch in still fluid: the 3/4-chord flow angle is the virtual camber + incidence, toward the hub."""
    c, radius, xp = 0.05, 0.18, 0.25
    vc = aero.virtual_camber(c, radius, xp)
    assert vc["camber_ratio"] == pytest.approx(c / (8 * radius))
    phi = np.linspace(0, 2 * np.pi, 9)
    for spin in (1.0, -1.0):
        _, vel, e_le, n_hat = kinematics.chord_point_kinematics(phi, 0.0, 0.0, spin * 20.0, radius, xp * c - 0.75 * c)
        w = -vel
        alpha = np.arctan2((w * np.conj(n_hat)).real, (w * np.conj(-e_le)).real)
        assert np.allclose(alpha, -np.arctan(vc["three_quarter_chord_shift"]))     # negative: lift toward the hub


def test_theodorsen_limits():
    assert aero.theodorsen(0.0) == pytest.approx(1.0)
    c = aero.theodorsen(0.2)               # exact: 0.7276 - 0.1886i
    assert abs(c - (0.7276 - 0.1886j)) < 0.02 and c.imag < 0
    assert aero.theodorsen(50.0).real == pytest.approx(0.5, abs=0.01)


# ---------------------------------------------------------------- symmetries
def test_rotational_symmetry(uuv):
    omega, phase, v = _random_points(24, seed=1)
    psi = np.random.default_rng(2).uniform(0.0, 2.0 * np.pi, omega.size)
    a = evaluate_many(uuv, omega, phase, v.real, v.imag)
    vr = np.exp(1j * psi) * v
    b = evaluate_many(uuv, omega, phase + psi, vr.real, vr.imag)
    ok = _converged_mask(a, b)
    assert ok.mean() > 0.8
    fa = (a["fx"] + 1j * a["fz"])[ok]
    fb = (b["fx"] + 1j * b["fz"])[ok]
    scale = np.abs(fa).max()
    assert np.max(np.abs(fb - np.exp(1j * psi[ok]) * fa)) < 1e-4 * scale
    assert np.allclose(a["power"][ok], b["power"][ok], rtol=1e-4, atol=1e-4 * np.abs(a["power"]).max())


def test_spin_reversal_mirror(uuv):
    omega, phase, v = _random_points(24, seed=3)
    a = evaluate_many(uuv, -omega, phase, v.real, v.imag)
    vc = np.conj(v)
    b = evaluate_many(uuv, omega, np.pi - phase, vc.real, vc.imag)
    ok = _converged_mask(a, b)
    assert ok.mean() > 0.8
    fa = (a["fx"] + 1j * a["fz"])[ok]
    fb = np.conj(b["fx"] + 1j * b["fz"])[ok]
    assert np.max(np.abs(fa - fb)) < 1e-4 * np.abs(fa).max()
    assert np.allclose(a["power"][ok], b["power"][ok], rtol=1e-4, atol=1e-4 * np.abs(a["power"]).max())
    assert np.allclose(a["torque"][ok], -b["torque"][ok], rtol=1e-4, atol=1e-4 * np.abs(a["torque"]).max())


def test_phase_periodicity(uuv):
    omega, phase, v = _random_points(12, seed=4)
    a = evaluate_many(uuv, omega, phase, v.real, v.imag)
    b = evaluate_many(uuv, omega, phase + 2 * np.pi, v.real, v.imag)
    ok = _converged_mask(a, b)
    assert ok.mean() > 0.8
    for key in ("fx", "fz", "power"):
        assert np.allclose(a[key][ok], b[key][ok], rtol=1e-6, atol=1e-6)
        # unconverged (limit-cycle averaged) points agree to the cycle spread
        assert np.allclose(a[key], b[key], rtol=1e-2, atol=1e-2 * np.abs(a[key]).max())


def test_hover_force_turns_with_phase_and_sits_near_ideal_direction(uuv):
    phases = np.radians([0.0, 90.0, 180.0, 270.0])
    res = evaluate_many(uuv, rpm_to_omega(200.0), phases, 0.0, 0.0)
    f = res["fx"] + 1j * res["fz"]
    dev = np.angle(f / kinematics.ideal_force_direction(phases))
    assert np.all(np.abs(dev) < np.radians(15.0))            # d(gamma) convention
    assert np.allclose(np.abs(f), np.abs(f[0]), rtol=1e-5)    # exact rotational symmetry in still fluid


# ---------------------------------------------------------------- robustness
def test_no_nan_over_envelope_and_mostly_converged(uuv):
    rpm = np.linspace(-350.0, 350.0, 9)
    phase = np.radians(np.arange(0.0, 360.0, 45.0))
    speed = np.array([0.0, 0.5, 1.5])
    heading = np.radians(np.arange(0.0, 360.0, 90.0))
    R, P, S, H = np.meshgrid(rpm, phase, speed, heading, indexing="ij")
    res = evaluate_many(uuv, rpm_to_omega(R), P, S * np.cos(H), S * np.sin(H))
    for key in ("fx", "fz", "torque", "power"):
        assert np.all(np.isfinite(res[key]))
    assert res["converged"].mean() > 0.95
    # still fluid converges everywhere, and shaft power is non-negative there
    still = S == 0.0
    assert res["converged"][still].all() and np.all(res["power"][still] >= -1e-9)
    # bounded loads (no blow-up of the momentum solution)
    assert np.max(np.hypot(res["fx"], res["fz"])) < 2000.0


def test_stopped_rotor_is_blade_drag_in_free_stream(uuv):
    res = evaluate(uuv, 0.0, 0.3, (1.2, -0.4))
    assert res.converged and np.all(np.isfinite(res.force))
    v = np.array([1.2, -0.4])
    assert res.force @ v > 0.0                              # net drag along the stream
    assert res.power == 0.0
    small = evaluate(uuv, 1e-4, 0.3, (1.2, -0.4))           # continuous as omega -> 0+
    assert np.allclose(small.force, res.force, rtol=1e-3, atol=1e-3)


def test_high_advance_ratio_degrades_gracefully(uuv):
    res = evaluate_many(uuv, rpm_to_omega(np.array([5.0, 20.0, 40.0])), np.radians(90.0), -1.5, 0.0)
    assert np.all(np.isfinite(res["fx"])) and res["converged"].all()
    assert np.all(res["fx"] < 0.0)                          # lambda >> 1: net drag, no thrust


# ---------------------------------------------------------------- momentum balance
def test_mass_flow_speed_smooth_max_and_unique_inflow():
    k = np.linspace(1e-3, 4.0, 4001)
    # exact in hover (a = k), Glauert far from the kink, hard max for delta = 0
    assert np.allclose(mass_flow_speed(k * k, k, 0.5), k, rtol=1e-12)
    assert np.allclose(mass_flow_speed(np.full_like(k, 400.0), k, 0.5), 20.0, rtol=0.01)
    assert np.allclose(mass_flow_speed((k - 1.0) ** 2, k, 0.0), np.maximum(np.abs(k - 1.0), k))
    # h(k) = k U strictly increasing with dh/dk >= 0.25 U for every inflow (axial descent included)
    for cpar in np.linspace(-3.0, 3.0, 25):
        for vperp in (0.0, 0.5, 2.0):
            a2 = k * k + 2 * cpar * k + cpar ** 2 + vperp ** 2
            u = mass_flow_speed(a2, k, 0.5)
            assert np.all(np.diff(k * u) / np.diff(k) >= 0.25 * u[1:])
    # the Newton solver returns the root, also at the old vertical tangent (descent at 2 v_h)
    q = np.array([1.0, 1.0, 1.0, 0.3])
    v0 = np.array([-2.0, -1.0, 0.5 + 0.5j, -3.0 + 0j])
    kap = _half_tube_speed(q, v0, np.ones(4, complex), np.zeros(4), 0.5)
    a2 = np.abs(v0 + kap) ** 2
    assert np.allclose(kap * mass_flow_speed(a2, kap, 0.5), q, rtol=1e-10)


def test_recirculation_weight_limits():
    v = np.array([1.0 + 0j, 1.0, 1.0, 1.0])
    vinf = np.array([0.0, 1.0, 1.0j, -1.0])             # hover, climb, edgewise, descent at v
    beta = recirculation_weight(vinf, v, 0.7)
    assert beta[0] == 0.0 and beta[1] == 0.0 and beta[2] == 0.0 and beta[3] == 1.0


def test_descent_cone_smooth_and_converged(uuv):
    """350 rpm, |V| = 1.5 m/s along the ideal force (vortex-ring-like state): the old
    balance jumped ~155 N / ~410 W between 270 and 274 deg and did not converge."""
    ang = np.radians(np.arange(230.0, 311.0, 2.0))
    res = evaluate_many(uuv, rpm_to_omega(350.0), 0.0, 1.5 * np.cos(ang), 1.5 * np.sin(ang))
    assert res["converged"].mean() > 0.95
    f = res["fx"] + 1j * res["fz"]
    assert np.max(np.abs(np.diff(f))) < 0.02 * np.abs(f).max()
    assert np.max(np.abs(np.diff(res["power"]))) < 0.02 * np.abs(res["power"]).max()


# ---------------------------------------------------------------- validation
BENEDICT = (("benedict_4blade", 1800, 1.91, 28.0, 38.5), ("benedict_3blade", 2000, 1.47, 27.0, 30.0))


def test_benedict_hover_power_within_band_and_tilt_in_sense_of_rotation():
    """Benedict (2010): 28 W (4 blades, 1800 rpm), 27 W (3 blades, 2000 rpm); resultant tilted
    38.5 / 30 deg.  Band: power within 35 % (physics only); the tilt lies in the sense of rotation
    (-x for omega > 0, docs/propeller_reference.md) and is larger than the lag alone gives."""
    for name, rpm, _thrust, power, _tilt in BENEDICT:
        res = evaluate(load_rotor(name), rpm_to_omega(rpm), 0.0, (0.0, 0.0))
        assert res.converged
        assert abs(res.power / power - 1) < 0.35
        tilt_rotation = tilt_in_rotation_sense_deg(res.force, rpm_to_omega(rpm))
        assert tilt_rotation > 10.0


def test_tilt_in_rotation_sense_follows_the_spin():
    """Leaning toward -x is the sense of rotation for omega > 0 and against it for omega < 0."""
    lean_minus_x = (-np.sin(np.radians(20.0)), -np.cos(np.radians(20.0)))
    assert tilt_in_rotation_sense_deg(lean_minus_x, 1.0) == pytest.approx(20.0)
    assert tilt_in_rotation_sense_deg(lean_minus_x, -1.0) == pytest.approx(-20.0)


@pytest.mark.xfail(strict=True, reason="issue-12 target not met: thrust -42 / -29 %, tilt 16.7 / 12.8 deg "
                   "against 38.5 / 30 (README, model-fidelity targets)")
def test_benedict_hover_targets():
    """Issue 12: thrust and power within 15 %, resultant tilt within 10 deg (in the sense of rotation)."""
    for name, rpm, thrust, power, tilt in BENEDICT:
        res = evaluate(load_rotor(name), rpm_to_omega(rpm), 0.0, (0.0, 0.0))
        tilt_rotation = tilt_in_rotation_sense_deg(res.force, rpm_to_omega(rpm))
        assert abs(np.hypot(*res.force) / thrust - 1) < 0.15
        assert abs(res.power / power - 1) < 0.15
        assert abs(tilt_rotation - tilt) < 10.0


@pytest.mark.parametrize("name", ["uuv", "tamu_baseline", "wind_tunnel_rig", "benedict_4blade", "benedict_3blade"])
def test_every_rotor_converges_with_plausible_figure_of_merit(name):
    """Issue 12: hover over the rotor's range converges and FM = T^1.5 / (sqrt(2 rho A) P) < 0.7
    (A = 2 R b, the projected area the wake leaves through).  The former blade force credited
    spurious shaft power and gave tamu_baseline 0.87-0.90 (and no convergence at 200-300 rpm)."""
    r = load_rotor(name)
    rpm = np.geomspace(50.0, 1000.0, 8) if r.rho > 100.0 else np.geomspace(200.0, 2000.0, 8)
    res = evaluate_many(r, rpm_to_omega(rpm), 0.0, 0.0, 0.0)
    assert res["converged"].all()
    thrust = np.hypot(res["fx"], res["fz"])
    fm = thrust ** 1.5 / np.sqrt(2.0 * r.rho * 2.0 * r.radius * r.span) / res["power"]
    assert np.all(fm > 0.1) and np.all(fm < 0.7)


@pytest.mark.parametrize("name", ["tamu_baseline", "uuv"])
def test_lossless_blade_on_circle_draws_no_shaft_power(name):
    """Zero pitch, no drag, full suction, no lag or apparent mass, still fluid: steady circulation
    on a circle sheds no vorticity, so potential flow gives it no shaft power.  With the lift
    oriented on the 3/4-chord flow but applied at c/4 (the former model) this returned -436 W
    (tamu_baseline) and -1718 W (uuv) at 600 rpm; the lumped-vortex force does no such work."""
    rotor = load_rotor(name).replace(amp_first=1e-9, amp_second=1e-9, k_profile=1e-9, span_efficiency=None,
                                     unsteady=False, added_mass=False, suction_re_low=1.0, suction_re_high=2.0)
    omega = rpm_to_omega(600.0)
    res = evaluate(rotor, omega, 0.0, (0.0, 0.0))
    scale = rotor.n_blades * np.abs(res.lift).mean() * omega * rotor.radius     # blade lift x blade speed
    # (the radial forces leave a small limit cycle here; its average is returned).  What is left
    # is positive induced power (+24 W for tamu_baseline): energy goes into the fluid, none comes out
    assert res.power > -0.01 * scale


def test_thrust_scales_with_rpm_squared():
    rotor = load_rotor("benedict_4blade")
    rpm = np.array([400.0, 800.0, 1200.0, 1600.0, 2000.0])
    res = evaluate_many(rotor, rpm_to_omega(rpm), 0.0, 0.0, 0.0)
    thrust = np.hypot(res["fx"], res["fz"])
    n = np.polyfit(np.log(rpm), np.log(thrust), 1)[0]
    assert 1.95 < n < 2.05
    m = np.polyfit(np.log(rpm), np.log(res["power"]), 1)[0]
    assert 2.8 < m < 3.1


def test_coefficients_consistent(uuv):
    omega = rpm_to_omega(np.array([150.0, 196.0, 250.0]))
    c = thrust_coefficients(uuv, omega, 1.5, np.radians(96.0))
    assert np.allclose(c["eta"], c["lambda"] * c["K_T"] / c["K_Q"])
    assert np.allclose(c["lambda"], 1.5 / (omega * uuv.radius))


def _fig16_peak(uuv):
    lam = np.linspace(0.1, 0.9, 17)
    c = thrust_coefficients(uuv, 0.5 / (lam * uuv.radius), 0.5, np.radians(96.0))
    eta = np.where((c["thrust"] > 0) & (c["power"] > 0), c["eta"], np.nan)
    i = np.nanargmax(eta)
    return lam, c, lam[i], eta[i]


def test_fig16_efficiency_peak_band(uuv):
    lam, c, lam_peak, eta_peak = _fig16_peak(uuv)
    assert 0.30 <= lam_peak <= 0.65         # paper: 0.42
    assert 0.45 <= eta_peak <= 0.90         # paper: 0.66
    assert np.all(np.diff(c["K_T"]) < 0)    # thrust coefficient falls with advance ratio


@pytest.mark.xfail(strict=True, reason="issue-12 target not met: peak 0.54 at lambda 0.55-0.6 "
                   "(README, model-fidelity targets)")
def test_fig16_targets(uuv):
    """Issue 12: Fig. 16 peak efficiency within 10 % of 0.66 and its lambda within 15 % of 0.42."""
    _, _, lam_peak, eta_peak = _fig16_peak(uuv)
    assert abs(eta_peak / 0.66 - 1) < 0.10
    assert abs(lam_peak / 0.42 - 1) < 0.15


_POWER_POINTS = [(165.0, (-0.1, 0.0), 0.0, 110.0), (150.0, (-0.1, 0.0), np.pi, 87.0),
                 (243.0, (0.0, -0.5), 0.5 * np.pi, 329.0), (183.0, (0.0, -0.5), 0.5 * np.pi, 134.0),
                 (196.0, (-1.5, 0.0), 0.0, 80.0)]


def _power_errors(uuv):
    om = rpm_to_omega([p[0] for p in _POWER_POINTS])
    vx = np.array([p[1][0] for p in _POWER_POINTS])
    vz = np.array([p[1][1] for p in _POWER_POINTS])
    direction = np.array([p[2] for p in _POWER_POINTS])
    target = np.array([p[3] for p in _POWER_POINTS])
    phase, res = phase_for_direction(uuv, om, (vx, vz), direction)
    assert np.all(np.abs(res["angle_error"]) < 1e-4) and res["converged"].all()
    return phase, res["power"] / target - 1.0


def test_published_power_points(uuv):
    """Table 7 (fitted, k_profile) within 2 %; Table 8 (held out) within the issue's 20 %;
    Table 6 cruise is the documented gap (above the paper, < +100 %)."""
    phase, err = _power_errors(uuv)
    assert np.all(np.abs(err[:2]) < 0.02)
    assert np.all(np.abs(err[2:4]) < 0.20)
    assert 0.0 < err[4] < 1.0
    # pure forward thrust near the paper's ~90-96 deg design phase (this convention)
    assert 80.0 < np.degrees(phase[4]) < 100.0


@pytest.mark.xfail(strict=True, reason="issue-12 target not met: the 196 rpm cruise point gives +80 % "
                   "(its thrust is 1.7x the paper's, README)")
def test_table6_cruise_power_target(uuv):
    """Issue 12: the Table 6 cruise power within 20 %."""
    _, err = _power_errors(uuv)
    assert abs(err[4]) < 0.20


def test_fig9_inflow_raises_lift_lowers_thrust():
    """Seed Fig. 9 text, with the Table 4 baseline rotor in water at 400 rpm."""
    rotor = load_rotor("tamu_baseline")
    phase = np.radians(np.arange(0.0, 360.0, 15.0))
    still = evaluate_many(rotor, rpm_to_omega(400.0), phase, 0.0, 0.0)
    moving = evaluate_many(rotor, rpm_to_omega(400.0), phase, -1.0, 0.0)
    assert (-moving["fz"]).mean() > (-still["fz"]).mean() + 2.0      # N
    assert moving["fx"].mean() < still["fx"].mean() - 2.0
    assert moving["fx"].max() < 0.8 * still["fx"].max()                # "thrust reduces drastically"
