"""The wind inversion of the adaptive turbine NMPC balances the augmented rotor equation.

A known rotor-torque deficit (an iced rotor: the plant's acceleration is the reduced model's
plus d < 0) is put in a defect network's bias; the inversion with the network's d_net
(RotorDefect) must recover the true wind, the reduced model's alone reads the deficit as a
lower wind.  Independent reference: the wind the rotor equation was built at.  The slow test
checks that a wind measurement (the preview-sensor twin of wind_icing) lets the network hold
the iced rotor, against the same run with learning off.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import cosim.models
from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.turbine.estimation import TurbineStateEstimator
from cosim.controllers.turbine.nmpc import RotorDefect, power_controlled_model, wind_estimator

WIND = 16.0                      # m/s, the true rotor-effective wind
DEFECT = -0.05                   # rad/s^2: J d = -1.9 MN m, ~45 % of the rated aero torque


@pytest.fixture(scope="module")
def setup():
    model = power_controlled_model(cosim.models.reduced_model("nrel5mw"))
    net = DefectNetwork.for_model(model, defect_states=("rotor_speed", "tower_top_vel"))
    p = net.params.copy()
    p[net.n_params - net.n_outputs] = DEFECT / net.output_scale[0]   # bias b of the rotor row
    assert abs(net.predict(np.zeros(net.n_inputs), p)[0] - DEFECT) < 1e-12
    return model, net, p


def _steady_plant(model):
    """x (6,) and u (2,) of a rotor at rated speed and 12 deg pitch in WIND, whose generator
    torque balances the iced aerodynamic torque M_a(WIND) + J DEFECT (steady rotor)."""
    prm = model.params
    x = np.array([1.2671, 0.0, 0.0, np.radians(12.0), 0.0, 0.0])
    m_a = float(prm.aero(x, [WIND])[0])
    x[5] = (m_a + prm.turbine.drivetrain_inertia * DEFECT) / prm.gear_ratio
    return x, np.array([x[3], prm.gear_ratio * x[5] * x[0]])


def test_augmented_inversion_recovers_the_wind_the_clean_one_does_not(setup):
    model, net, p = setup
    x, u = _steady_plant(model)
    d = RotorDefect(model, lambda: (net, p))(x, u)
    assert d == pytest.approx(DEFECT, abs=1e-12)
    invert = wind_estimator(model, newton_steps=12)
    assert float(invert(x, 0.0 - d, 14.0)) == pytest.approx(WIND, abs=0.02)
    assert float(invert(x, 0.0, 14.0)) < WIND - 1.0          # the deficit read as lower wind
    assert RotorDefect(model, lambda: (None, None))(x, u) == 0.0   # learning off: no term


def test_estimator_with_the_network_term_converges_to_the_true_wind(setup):
    model, net, p = setup
    x, u = _steady_plant(model)
    settings = SimpleNamespace(speed_corner=10.0, pitch_corner=6.0, torque_corner=10.0,
                               acc_corner=10.0, tower_leak=0.1, notch_frequency=0.0,
                               wind_free_stream=False)
    inputs = {"gen_speed": x[0] * model.params.gear_ratio, "pitch": x[3],
              "gen_torque": x[5], "tower_top_acc": 0.0}
    est = {}
    for name, defect in (("aug", RotorDefect(model, lambda: (net, p))), ("clean", None)):
        e = TurbineStateEstimator(model, lambda: settings, lambda t, v: np.array([v]),
                                  defect=defect)
        for k in range(20):
            e.measure(0.05 * k, inputs, u)
        est[name] = e.wind_estimate
    assert est["aug"] == pytest.approx(WIND, abs=0.05)
    assert est["clean"] < WIND - 1.0


@pytest.mark.slow
def test_preview_wind_makes_the_icing_defect_learnable(tmp_path):
    """scenarios/wind_icing_preview.toml (240 s, ice 0 -> 1): with a wind measurement the
    network holds the iced rotor, against its own learning-off twin (measured: mean
    Omega/Omega* - 1 after 100 s -0.033 on, -0.191 off; std 0.038 on, 0.084 off)."""
    from cosim.run.scenario_runner import run_scenario
    from tests.helpers import ROOT

    m = {}
    for label, adaptive in (("on", True), ("off", False)):
        res = run_scenario(ROOT / "scenarios" / "wind_icing_preview.toml", tmp_path / label,
                           overrides=[f"components.ctrl.parameters.adaptive={str(adaptive).lower()}"])
        assert res.ok, res.error
        m[label] = res.metrics
    assert abs(m["on"]["rotor_speed_error_mean"]) < 0.08
    assert abs(m["off"]["rotor_speed_error_mean"]) > 2 * abs(m["on"]["rotor_speed_error_mean"])
    assert m["on"]["rotor_speed_std"] < 0.7 * m["off"]["rotor_speed_std"]
    assert m["on"]["power_mean_w"] > m["off"]["power_mean_w"] + 0.5e6
