"""The headline turbine NMPC's learning under equal information (issue 24, item 6;
docs/results/turbine-headline.md), on the scenarios' own NMPC entry (measured signals only):

- adaptive claim: in the paper's gust (scenarios/wind_ecg.toml, 35 s: the gust is 20-30 s) the
  rotor-row defect network without the gate lowers the rotor-speed overshoot to at most 0.7 x
  learning off's (measured 0.025 against 0.049 over 80 s); the test fails when learning is
  switched off (on and off then fly the same loop);
- the prediction gate (the scenarios' until the bias gate): while its network does not predict
  better than the reference model the gated NMPC flies learning off's closed loop (rotor speed
  equal to 1e-9 rad/s);
- the scenarios' bias gate opens in the gust and lowers its overshoot, and stays shut in
  turbulence (below).
"""
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
ECG = ROOT / "scenarios" / "wind_ecg.toml"
TURBULENCE = ROOT / "scenarios" / "wind_turbulence.toml"


def nmpc_run(tmp_path, tag: str, stop: float, scenario: Path = ECG, overrides=None, **params):
    """The scenario's nmpc entry for ``stop`` s, its parameters updated by ``params`` (and the
    scenario by ``overrides``)."""
    from cosim.run.scenario_runner import run_scenario
    from cosim.scenario.scenario_file import load_scenario
    from cosim.sweep.parameter_sweep import combinations, parse_axes

    ov = next(o for lab, o in combinations(parse_axes(load_scenario(scenario)["sweep"]))
              if lab["controller"] == "nmpc")
    ov = {**ov, "simulation.stop_time": stop, **(overrides or {})}
    ov["components.ctrl.parameters"] = {**ov["components.ctrl.parameters"], **params}
    res = run_scenario(scenario, tmp_path / tag, ov, plots=False)
    assert res.error is None, res.error
    return res


def test_rotor_row_learning_lowers_the_gust_overshoot(tmp_path):
    on = nmpc_run(tmp_path, "on", 35.0, gate_windows=0)
    off = nmpc_run(tmp_path, "off", 35.0, adaptive=False)
    assert off.metrics["rotor_speed_overshoot"] > 0.03          # the gust drives the rotor up
    assert on.metrics["rotor_speed_overshoot"] <= 0.7 * off.metrics["rotor_speed_overshoot"]
    assert on.metrics["ctrl"]["solver_failures"] == 0


@pytest.mark.slow
def test_prediction_gate_shut_flies_learning_off(tmp_path):
    on = nmpc_run(tmp_path, "on", 35.0, gate_test="prediction", gate_windows=10,
                  gate_ratio=[0.7, 0.9])
    off = nmpc_run(tmp_path, "off", 35.0, adaptive=False)
    assert on.metrics["ctrl"]["gate_open_fraction"] == 0.0
    np.testing.assert_allclose(on.series["plant.rotor_speed"], off.series["plant.rotor_speed"],
                               rtol=0, atol=1e-9)


def test_the_bias_gate_opens_in_the_gust_and_lowers_its_overshoot(tmp_path):
    """The scenario's own entry, gate_test = "bias" (the reference model's rotor error
    systematic over 25 windows, t from 8 to 12): in the gust the gate opens and the overshoot
    falls to at most 0.85 x learning off's (measured over 80 s: 0.039-0.043 against 0.050-0.051
    on three sensor seeds). The gain is the learning's: with ``defect_learning_rate = 0`` the
    gate opens the same way and the overshoot is learning off's, and with learning off there
    is no gate at all."""
    on = nmpc_run(tmp_path, "bias", 35.0)
    off = nmpc_run(tmp_path, "off", 35.0, adaptive=False)
    assert on.metrics["ctrl"]["gate_open_fraction"] > 0.05
    assert on.metrics["rotor_speed_overshoot"] <= 0.85 * off.metrics["rotor_speed_overshoot"]
    assert on.metrics["ctrl"]["solver_failures"] == 0


def test_the_bias_gate_stays_shut_in_turbulence(tmp_path):
    """The same entry in Fig. 3's turbulence (scenarios/wind_turbulence.toml, 18 m/s, seed 1,
    60 s): the reference model's rotor error is zero-mean, the bias gate does not open and the
    loop is learning off's (on 24 seed-speed cases outside the suite, 300 s: open in <= 0.2 % of
    the windows, on / off 0.99988-1.0 on every one)."""
    wind = {"components.wind.parameters.duration": 60.0}
    runs = {tag: nmpc_run(tmp_path, tag, 60.0, TURBULENCE, wind, **extra)
            for tag, extra in (("on", {}), ("off", {"adaptive": False}))}
    assert runs["on"].metrics["ctrl"]["gate_open_fraction"] <= 0.01
    assert runs["on"].metrics["rotor_speed_std"] == pytest.approx(
        runs["off"].metrics["rotor_speed_std"], rel=2e-3)
