"""Equal information for the turbine controllers: TurbineSensors (noise statistics, preview
delay), the wind estimators of cosim.controllers.turbine.estimation against the plant's steady
BEM operating points (cosim.models.turbine.operating, independent of the reduced model's table
lookup), and the NMPC on measured signals in closed loop with the bundled plant FMU."""
import numpy as np
import pytest

import cosim.models
from cosim.controllers.turbine.estimation import RotorWindEKF, steady_wind
from cosim.controllers.turbine.nmpc import power_controlled_model
from cosim.controllers.turbine.sensors import CHANNELS, TurbineSensors
from cosim.models.turbine.operating import OperatingPoints
from cosim.models.turbine.params import turbine_params

P5 = turbine_params("nrel5mw")
OMEGA_R = P5.rated_rotor_speed
SENSED = ("gen_speed", "rotor_speed", "pitch", "gen_torque", "elec_power", "tower_top_acc")


@pytest.fixture(scope="module")
def model():
    return power_controlled_model(cosim.models.reduced_model("nrel5mw"))


def test_sensor_noise_has_the_documented_std_and_the_wind_its_delay():
    s = TurbineSensors("sens", seed=3, wind_delay=0.5)
    s.setup(0.0)
    truth = {c: 1.0 + i for i, c in enumerate(CHANNELS)}
    rows = []
    for k in range(4000):
        s.set_inputs({**truth, "wind_speed": 0.1 * k})        # a ramp on the wind channel
        s.step(0.05 * k, 0.05)
        rows.append([s.outputs[c] for c in CHANNELS])
    rows = np.array(rows)
    for i, c in enumerate(CHANNELS[:-1]):
        sigma = s.p(f"{c}_noise")
        assert np.std(rows[:, i]) == pytest.approx(sigma, rel=0.05)
        assert abs(np.mean(rows[:, i]) - truth[c]) < 4 * sigma / np.sqrt(len(rows))
    # wind: 0.5 s = 10 samples late; the noise is 0.5 m/s
    lag = rows[100:, -1] - 0.1 * (np.arange(100, 4000) - 10)
    assert abs(np.mean(lag)) < 0.05 and np.std(lag) == pytest.approx(0.5, rel=0.05)
    again = TurbineSensors("sens", seed=3, wind_delay=0.5)
    again.setup(0.0)
    again.set_inputs({**truth, "wind_speed": 0.0})
    again.step(0.0, 0.05)
    assert again.outputs["gen_speed"] == rows[0, 0]           # same seed, same noise


@pytest.mark.parametrize("wind", [13.0, 16.0, 20.0])
def test_steady_inversion_recovers_the_wind_of_the_plant_operating_point(model, wind):
    op = OperatingPoints("nrel5mw")(wind)     # steady BEM of the plant's rotor
    v = steady_wind(model, op["rotor_speed"], op["pitch"], op["gen_torque"], guess=wind - 3)
    assert v == pytest.approx(wind, abs=0.3)


def test_rosco_ekf_converges_to_the_steady_wind(model):
    op = OperatingPoints("nrel5mw")(17.0)
    ekf = RotorWindEKF(model)
    ekf.start(op["rotor_speed"], 14.0)
    for _ in range(int(120 / 0.05)):
        v = ekf.update(0.05, op["rotor_speed"], op["pitch"], op["gen_torque"])
    v_model = steady_wind(model, op["rotor_speed"], op["pitch"], op["gen_torque"])
    assert v == pytest.approx(v_model, abs=0.2)
    assert v == pytest.approx(17.0, abs=0.4)


def _measured_scenario(wind_source, wind_params, stop, plant_params, ctrl_params):
    from tests.controllers.test_turbine_nmpc import _scenario

    conns = ["wind.wind_speed -> plant.wind_speed"]
    conns += [f"plant.{s} -> sens.{s}" for s in SENSED]
    conns += [f"sens.{s} -> ctrl.{s}" for s in ("gen_speed", "pitch", "gen_torque",
                                                  "tower_top_acc")]
    conns += ["ctrl.pitch_command -> plant.pitch_command",
              "ctrl.gen_torque_command -> plant.gen_torque_command"]
    return _scenario("nmpc_turbine", conns, wind_source, wind_params, stop, plant_params,
                     ctrl_params, extra={"sens": {"controller": "turbine_sensors"}})


def test_nmpc_on_measured_signals_regulates_and_estimates_the_wind(tmp_path):
    """No wind input and no plant states: the NMPC regulates rated speed at 16 m/s from the
    noisy sensors, with the rotor-effective wind estimated within 0.5 m/s."""
    import pandas as pd

    from cosim.run.scenario_runner import run_scenario

    op = OperatingPoints("nrel5mw")(16.0)
    plant = {"rotor_speed_0": 1.03 * OMEGA_R, "pitch_0": op["pitch"], "init_steady": 1,
             "gen_torque_0": P5.rated_gen_torque}
    res = run_scenario(_measured_scenario("wind_steady", {"speed": 16.0}, 20.0, plant,
                                          {"adaptive": True}), tmp_path / "run")
    assert res.ok, res.error
    d = pd.read_csv(tmp_path / "run" / "results.csv")
    late = d["time"] >= 12.0
    om = d["plant.rotor_speed"][late].to_numpy()
    assert np.max(np.abs(om / OMEGA_R - 1)) < 0.01
    assert abs(d["ctrl.wind_filtered"][late].mean() - 16.0) < 0.5
    m = res.metrics["ctrl"]
    assert m["solver_failures"] <= 2
    assert np.isfinite(m["prediction_error_untrained_last"])


@pytest.mark.slow
def test_equal_information_turbulence_nmpc_below_pi(tmp_path):
    """Held-out seed, 18 m/s, 120 s category-A turbulence: the adaptive NMPC on measured
    signals regulates the rotor speed better than the baseline PI on the same sensors."""
    import importlib.util
    from pathlib import Path

    from cosim.run.scenario_runner import run_scenario

    spec = importlib.util.spec_from_file_location(
        "eq", Path(__file__).resolve().parents[2] / "benchmarks" / "turbine_equal_information.py")
    eq = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(eq)
    std = {}
    for kind in ("pi", "nmpc"):
        res = run_scenario(eq.turbulence(kind, 18.0, 11, 120.0), tmp_path / kind)
        assert res.ok, res.error
        std[kind] = res.metrics["rotor_speed_std"]
    assert std["nmpc"] < 0.9 * std["pi"]


@pytest.mark.parametrize("free_stream", [True, False])
def test_free_stream_wind_adds_the_tower_velocity_back(model, free_stream):
    """A rotor in the plant's steady state at the relative wind 15.5 m/s (steady BEM,
    OperatingPoints) on a tower top moving downwind at 0.5 m/s (acceleration leak x 0.5, so the
    leaky integral settles at 0.5): with ``wind_free_stream`` the estimate is the free stream
    15.5 + 0.5 = 16 m/s, without it the relative wind 15.5 m/s."""
    from types import SimpleNamespace

    from cosim.controllers.turbine.estimation import TurbineStateEstimator

    leak, vt = 0.1, 0.5
    op = OperatingPoints("nrel5mw")(15.5)
    s = SimpleNamespace(speed_corner=10.0, pitch_corner=6.0, torque_corner=10.0,
                        acc_corner=10.0, tower_leak=leak, notch_frequency=0.0,
                        wind_free_stream=free_stream)
    e = TurbineStateEstimator(model, lambda: s, lambda t, v: np.array([v]))
    inputs = {"gen_speed": op["rotor_speed"] * P5.gear_ratio, "pitch": op["pitch"],
              "gen_torque": op["gen_torque"], "tower_top_acc": leak * vt}
    u = np.array([op["pitch"], P5.gear_ratio * op["gen_torque"] * op["rotor_speed"]])
    for k in range(4000):
        x, _, _ = e.measure(0.05 * k, inputs, u)
    assert x[2] == pytest.approx(vt, rel=1e-6)
    assert e.wind_estimate == pytest.approx(15.5 + vt if free_stream else 15.5, abs=0.15)
