"""The CP-model scale factors (vehicle.cp_thrust_scale, vehicle.cp_power_scale) act where CP loads are used."""

from pathlib import Path

import numpy as np
import pytest

from cyclo_ocp.spec.errors import ProblemError
from cyclo_ocp.spec.loading import load_problem
from cyclo_ocp.spec.prepare import load_model
from cyclo_ocp.spec.reference_check import reference_model

ROOT = Path(__file__).resolve().parents[1]
HEAVE = ROOT / "problems" / "heave.yaml"


def _model(thrust=None, power=None):
    sets = []
    if thrust is not None:
        sets.append(f"vehicle.cp_thrust_scale={thrust}")
    if power is not None:
        sets.append(f"vehicle.cp_power_scale={power}")
    return load_model(load_problem(HEAVE, sets), "test")


def _point(model):
    """A state moving through the water and controls with every CP turning at its own phase."""
    x = np.zeros(12)
    x[2], x[6], x[8], x[11] = 5.0, 0.6, -0.2, 0.05
    u = np.zeros(model.nu)
    for k, cp in enumerate(model.cps):
        u[model.channel_index(f"{cp.name}_speed")] = (12.0 + 3.0 * k) * (-1) ** k
        u[model.channel_index(f"{cp.name}_phase")] = 0.7 + 0.9 * k
    return x, u


def _cp_loads(model, x, u, current=(0.1, 0.0, 0.0)):
    """(CP generalised force, CP powers) at a point.

    The force is the propulsors' minus the same with every CP stopped: the stopped screw's
    drag cancels, and so does nothing of the CPs' that a factor would scale (a stopped CP's
    force is the map's too, scaled alike).
    """
    _, _, tau_prop = model.hydro(x, u, current)
    stopped = u.copy()
    for cp in model.cps:
        stopped[model.channel_index(f"{cp.name}_speed")] = 0.0
    _, _, tau_stopped = model.hydro(x, stopped, current)
    _, power = model.loads(x, u, current)
    powers = np.array(power).ravel()
    cp_power = powers[[model.power_names.index(cp.name) for cp in model.cps]]
    return np.array(tau_prop - tau_stopped).ravel(), cp_power


def test_default_factors_build_the_unscaled_model():
    base = _model()
    assert base is _model(1.0, 1.0)  # the same cached configuration: nothing inserted at 1.0
    assert base.config.cp_scale.thrust == 1.0 and base.config.cp_scale.power == 1.0


@pytest.mark.parametrize("make_ref", [False, True], ids=["surrogate", "reference_map"])
def test_thrust_and_power_scale_act_on_the_cp_loads(make_ref):
    base, thrust, power = _model(), _model(thrust=1.3), _model(power=0.7)
    if make_ref:  # the reference check's model is scaled as the OCP's
        base, thrust, power = (reference_model(m) for m in (base, thrust, power))
    x, u = _point(base)
    tau0, p0 = _cp_loads(base, x, u)
    tau_t, p_t = _cp_loads(thrust, x, u)
    tau_p, p_p = _cp_loads(power, x, u)
    assert np.min(np.abs(p0)) > 0.1 and np.linalg.norm(tau0[[0, 2]]) > 1.0  # a point where the CPs work
    # forces scale with the thrust factor; the moments too, but for the reaction torque of the power
    np.testing.assert_allclose(tau_t[:3], 1.3 * tau0[:3], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p_t, p0, rtol=1e-12)
    np.testing.assert_allclose(p_p, 0.7 * p0, rtol=1e-12)
    np.testing.assert_allclose(tau_p[:3], tau0[:3], rtol=1e-12, atol=1e-12)
    assert not np.allclose(tau_p[4], tau0[4])  # pitch moment carries the (scaled) reaction torque


@pytest.mark.parametrize("bad", ["vehicle.cp_thrust_scale=5", "vehicle.cp_power_scale=0.1"])
def test_factor_outside_the_range_is_refused_naming_the_key(bad):
    with pytest.raises(ProblemError) as exc:
        load_problem(HEAVE, [bad])
    assert exc.value.key == bad.split("=")[0]


def test_nmpc_plant_keeps_the_factors():
    """The closed loop's plant (reference map, perturbed hull) is scaled as the controller's model."""
    from cyclo_ocp.nmpc.plant import build_plant
    from cyclo_ocp.nmpc.waves import WaveField, WaveSettings

    base, thrust = _model(), _model(thrust=1.3)
    x, u = _point(base)
    waves = WaveField(WaveSettings())
    tau0, _ = _cp_loads(build_plant(base, waves, 0.25).vehicle, x, u)
    tau_t, _ = _cp_loads(build_plant(thrust, waves, 0.25).vehicle, x, u)
    np.testing.assert_allclose(tau_t[:3], 1.3 * tau0[:3], rtol=1e-12, atol=1e-12)
