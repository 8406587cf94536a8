"""The CP surrogate's energy form (issue 20): P - F . U >= 0 everywhere, the low-power trims
against the reference map, and the reference re-flight / envelope records of linearize."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from cyclo_ocp.propeller.surrogate import load_surrogate, surrogate_path

ROOT = Path(__file__).resolve().parent.parent


def _random_envelope(n, seed):
    """Uniform over the envelope: 0-350 rpm either sense, any phase, inflow |V| <= 2.5 m/s any direction."""
    rng = np.random.default_rng(seed)
    om = rng.uniform(-350.0, 350.0, n) * np.pi / 30
    ph = rng.uniform(0.0, 2 * np.pi, n)
    r, a = 2.5 * np.sqrt(rng.uniform(0.0, 1.0, n)), rng.uniform(0.0, 2 * np.pi, n)
    return om, ph, r * np.cos(a), r * np.sin(a)


def test_power_covers_the_work_on_the_flow_at_every_point_of_a_dense_random_set():
    """P >= F . U (U = -V the hub's velocity through the water) at 20 000 random points, on the
    compiled CasADi function the OCPs use (not only the numpy twin), and at the edge of the
    envelope where the fit has the least data."""
    sur = load_surrogate(surrogate_path("energy"))  # the shipped energy-form fit
    n = 20000
    om, ph, vx, vz = _random_envelope(n, seed=20)
    fx, fz, p = (np.asarray(v).ravel() for v in sur.function.map(n)(om, ph, vx, vz))
    slack = p + fx * vx + fz * vz
    assert slack.min() >= -1e-9, f"{np.mean(slack < 0):.2%} of points violate, worst {slack.min():.3g} W"
    # the rim: |V| = 2.5 m/s, 350 rpm
    th = np.linspace(0, 2 * np.pi, 400)
    for rpm in (-350.0, -90.0, 90.0, 350.0):
        fx, fz, p = sur.numpy_eval(rpm * np.pi / 30, th[::-1], 2.5 * np.cos(th), 2.5 * np.sin(th))
        assert np.min(p + fx * 2.5 * np.cos(th) + fz * 2.5 * np.sin(th)) >= -1e-9


def test_stopped_rotor_dissipates_and_draws_no_power():
    """At zero rpm P = 0 exactly and the energy balance is the fitted force's drag, F . V >= 0."""
    from cyclo_ocp.propeller.fit import stopped_rotor_drag_min

    sur = load_surrogate(surrogate_path("energy"))  # the shipped energy-form fit
    assert sur.power_form == "energy"
    assert stopped_rotor_drag_min(sur, 2.5, n_r=30, n_theta=361) > 0.0
    rng = np.random.default_rng(3)
    vx, vz, ph = rng.uniform(-2, 2, 500), rng.uniform(-2, 2, 500), rng.uniform(0, 7, 500)
    assert np.all(sur.numpy_eval(np.zeros(500), ph, vx, vz)[2] == 0.0)


@pytest.fixture(scope="module")
def cruise_trim():
    from cyclo_ocp.linear.problem import load_model, trim_condition, _schedule_guess
    from cyclo_ocp.linear.trim import solve_trim
    from cyclo_ocp.spec.loading import load_problem

    problem = load_problem(ROOT / "problems" / "cruise_lqr.yaml")
    model = load_model(problem, "cruise_lqr.yaml")
    cond = trim_condition(problem, model, "cruise_lqr.yaml")
    tp = solve_trim(model, cond, _schedule_guess(problem, model), (0.0, 0.0, 0.0), problem.linear.trim_tol)
    assert tp.success
    return model, tp


def test_cruise_lqr_cp_power_within_20_percent_of_the_reference_map(cruise_trim):
    """The minimum-power cruise trim sits in a low-power corner (about 110 rpm, 1.5 m/s): each
    CP's shaft power there on the surrogate the models use (the energy form) is within 20 % of
    the reference blade-element map's at the same operating point (issue 20; 7.67 W against
    6.45 W, +18.9 %: close to the line, the direct form gave -62 %)."""
    import casadi as ca

    from cyclo_ocp.nmpc.reference_map import reference_force_map
    from cyclo_ocp.physics.cycloidal import cp_load

    model, tp = cruise_trim
    sur, ref = load_surrogate().casadi_eval, reference_force_map()
    idx = {c.key: j for j, c in enumerate(model.channels)}
    nu = ca.DM(tp.x[6:12])
    for cp in model.cps:
        speed, phase = tp.u[idx[f"{cp.name}_rpm"]], tp.u[idx[f"{cp.name}_phase_deg"]]
        p_s = float(cp_load(nu, speed, phase, cp, sur)[1])
        p_r = float(cp_load(nu, speed, phase, cp, ref)[1])
        assert p_r > 0 and abs(p_s - p_r) <= 0.2 * p_r, f"{cp.name}: surrogate {p_s:.2f} W, reference {p_r:.2f} W"


def test_linearize_envelope_section_flags_a_trim_outside_the_fit():
    """The trim alone decides when no recovery was flown: 1.5 m/s of surge is inside, 3 m/s outside."""
    from cyclo_ocp.linear.report import envelope_section
    from cyclo_ocp.vehicle.model import get_model

    model = get_model("explorer_cp")
    u = np.zeros(model.nu)

    def section(speed):
        x = np.zeros(12)
        x[6] = speed
        return envelope_section(SimpleNamespace(model=model, trim=SimpleNamespace(x=x, u=u)), (0.0, 0.0, 0.0))

    inside = section(1.5)
    assert inside["surrogate_envelope_exceeded"] is False and inside["surrogate_envelope"]["worst"]["run"] == "trim"
    out = section(3.0)
    assert out["surrogate_envelope_exceeded"] is True
    assert out["surrogate_envelope"]["max_inflow_m_s"] > 2.5


def test_energy_form_structured_derivatives_are_exact_and_cost_at_most_a_quarter_more():
    """The energy form's structured path (G + J with the power row by the product rule, the
    loss's Hessian written out, cyclo_ocp.propeller.loss_jet) equals CasADi's AD of the plain
    expression to rounding, and its SX instruction counts stay within 1.25 x the direct form's
    (measured 1.23 x for G + J, 1.15 x for the Hessian)."""
    import casadi as ca

    sur, direct = load_surrogate(surrogate_path("energy")), load_surrogate(surrogate_path("direct"))
    y, gb = ca.SX.sym("y", 3), ca.SX.sym("gbar", 3)
    g = ca.vertcat(*sur._invariants_casadi(y[0], y[1], y[2]))
    plain = ca.Function("plain", [y, gb], [g, ca.jacobian(g, y), ca.hessian(ca.dot(gb, g), y)[0]])
    fs = sur._structured_functions()
    gs, Js = fs["gj"](y)
    struct = ca.Function("struct", [y, gb], [gs, Js, fs["w"](y, Js, gb)])
    rng = np.random.default_rng(11)
    pts = np.column_stack([rng.uniform(-13.0, 13.0, 30), rng.uniform(-2.5, 2.5, (30, 2))])
    pts[0] = [0.0, 0.8, -0.3]  # stopped rotor
    for yy in pts:
        w = rng.normal(size=3)
        for a, b in zip(plain(yy, w), struct(yy, w)):
            a, b = np.asarray(a), np.asarray(b)
            if b.shape[0] == 6:  # packed lower triangle of the symmetric Hessian
                b = np.array([[b[0], b[1], b[2]], [b[1], b[3], b[4]], [b[2], b[4], b[5]]]).reshape(3, 3)
            assert np.max(np.abs(a.reshape(b.shape) - b)) <= 1e-10 * max(1.0, np.max(np.abs(a)))
    fd = direct._structured_functions()
    for key in ("gj", "w"):
        assert fs[key].n_instructions() <= 1.25 * fd[key].n_instructions(), key
