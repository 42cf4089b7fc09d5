"""benchmarks/turbine_equal_information.py: --plant / --nmpc-model / --nmpc-set reach the
scenarios it runs (plant name, the NMPC's reduced model, learning on and off), and the
scenarios are valid (loaded by the runner's scenario checks)."""
import importlib.util
from pathlib import Path

import pytest


@pytest.fixture()
def eq():
    spec = importlib.util.spec_from_file_location(
        "eq_plant", Path(__file__).resolve().parents[2] / "benchmarks" / "turbine_equal_information.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_plant_option_reaches_the_scenarios(eq):
    assert eq.nmpc_model("nrel5mw_exudyn") == "nrel5mw_exudyn"    # its own tables
    assert eq.nmpc_model("windpact15") == "windpact15"
    eq.PLANT.update(plant="nrel5mw_exudyn", model=eq.nmpc_model("nrel5mw_exudyn"),
                    nmpc=eq.nmpc_keys(["wind_method=ekf", "speed_corner=4"]))
    on, off = eq.turbulence("nmpc", 15.0, 11, 120.0), eq.ecg("nmpc_off", 0, 40.0)
    for sc in (on, off):
        assert sc["components"]["plant"]["plant"] == "nrel5mw_exudyn"
        ctrl = sc["components"]["ctrl"]
        assert ctrl["controller"] == "nmpc_turbine"
        assert ctrl["parameters"]["model"] == "nrel5mw_exudyn"
        assert ctrl["parameters"]["wind_method"] == "ekf"
        assert ctrl["parameters"]["speed_corner"] == 4
    assert on["components"]["ctrl"]["parameters"]["adaptive"] is True
    assert off["components"]["ctrl"]["parameters"]["adaptive"] is False
    assert off["simulation"]["stop_time"] == 40.0
    from cosim.scenario.scenario_file import scenario_from_dict

    for sc in (on, off):
        assert scenario_from_dict(sc, Path("."))["components"]["plant"]["plant"] == "nrel5mw_exudyn"
    pi = eq.turbulence("pi", 15.0, 11, 120.0)
    assert pi["components"]["ctrl"]["parameters"] == {}
    assert "sens.gen_speed -> ctrl.gen_speed" in pi["connections"]


def test_nmpc_set_rejects_a_pair_without_value(eq):
    with pytest.raises(SystemExit):
        eq.nmpc_keys(["wind_method"])


def test_plant_set_reaches_every_plant(eq):
    eq.PLANT.update(plant="nrel5mw_exudyn", params=eq.nmpc_keys(["blade_torsion=1"], "--plant-set"))
    for sc in (eq.turbulence("pi", 18.0, 11, 120.0), eq.ecg("rosco", 0, 40.0)):
        params = sc["components"]["plant"]["parameters"]
        assert params["blade_torsion"] == 1 and params["init_steady"] == 1
    with pytest.raises(SystemExit, match="--plant-set"):
        eq.nmpc_keys(["blade_torsion"], "--plant-set")
