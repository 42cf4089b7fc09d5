"""The full-field wind through the plant FMU: a uniform field file gives the hub-point run
exactly, and the field file travels with a shipped (distributed) run as a content-addressed file."""
import numpy as np
import pytest

from cosim.models.turbine.turbulence_field import field_from_function, rotor_axes
from cosim.run.scenario_runner import run_scenario
from cosim.sweep.shipping import PREFIX, pack, run_job

OMEGA_R = 1.2671090


def _scenario(plant_params, wind, stop=4.0):
    return {
        "name": "fullfield_fmu", "seed": 0,
        "connections": ["wind.wind_speed -> plant.wind_speed", "plant.gen_speed -> ctrl.gen_speed",
                        "plant.pitch -> ctrl.pitch", "ctrl.pitch_command -> plant.pitch_command",
                        "ctrl.gen_torque_command -> plant.gen_torque_command"],
        "simulation": {"stop_time": stop, "step": 0.05},
        "components": {
            "plant": {"plant": "nrel5mw", "parameters": {
                "rotor_speed_0": OMEGA_R, "pitch_0": 0.25, "gen_torque_0": 43093.55,
                "init_steady": 1, **plant_params}},
            "wind": wind, "ctrl": {"controller": "turbine_pi"}},
        "metrics": {"rotor_speed_std": {"kind": "std", "signal": "plant.rotor_speed",
                                        "reference": OMEGA_R}},
        "output": {"plots": False},
    }


@pytest.fixture(scope="module")
def uniform_file(tmp_path_factory):
    y, z = rotor_axes(65.0, 5, 90.0)
    box = field_from_function(lambda t, y, z: 17.0 + 0 * t, np.arange(0.0, 10.0, 0.5), y, z)
    return box.save(tmp_path_factory.mktemp("field") / "uniform17.npz")


def _column(res, name):
    import csv

    with open(res.out_dir / "results.csv") as f:
        rows = list(csv.DictReader(f))
    return np.array([float(r[name]) for r in rows])


def test_uniform_field_file_equals_hub_point(tmp_path, uniform_file):
    steady = {"source": "wind_steady", "parameters": {"speed": 17.0}}
    hub = run_scenario(_scenario({"shear_exp": 0.0}, steady), tmp_path / "hub")
    full = run_scenario(_scenario({"wind_field_file": str(uniform_file), "shear_exp": 0.3},
                                  {"source": "wind_turbulence", "parameters": {
                                      "model": "full_field", "field_file": str(uniform_file)}}),
                        tmp_path / "full")
    assert hub.ok and full.ok
    a, b = _column(hub, "plant.rotor_speed"), _column(full, "plant.rotor_speed")
    np.testing.assert_allclose(b, a, rtol=1e-9)
    assert np.ptp(a) > 1e-4          # the run is not trivially steady
    np.testing.assert_allclose(_column(full, "wind.wind_speed"), 17.0, rtol=1e-6)


def test_field_file_is_shipped_by_content(tmp_path, uniform_file, monkeypatch):
    from cosim.run.scenario_runner import load

    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path / "worker"))
    field = {"source": "wind_turbulence", "parameters": {"model": "full_field",
                                                         "field_file": str(uniform_file)}}
    sc = load(_scenario({"wind_field_file": str(uniform_file)}, field, stop=2.0))
    blobs = {}
    job = pack(sc, blobs)
    assert job.scenario["components"]["plant"]["parameters"]["wind_field_file"].startswith(PREFIX)
    assert job.scenario["components"]["wind"]["parameters"]["field_file"].startswith(PREFIX)
    assert len(job.files) == 1     # one file, sent once
    out = run_job(job, *blobs.values(), digests=tuple(blobs))
    assert out["error"] is None
    direct = run_scenario(sc, tmp_path / "direct")
    assert out["metrics"]["rotor_speed_std"] == pytest.approx(direct.metrics["rotor_speed_std"],
                                                              rel=1e-12)


def test_missing_field_file_is_an_input_error(tmp_path):
    bad = {"source": "wind_turbulence", "parameters": {"model": "full_field"}}
    with pytest.raises(ValueError, match="field_file"):
        run_scenario(_scenario({}, bad), tmp_path / "bad")


@pytest.mark.slow
def test_fig3_full_field_floor(tmp_path):
    """Issue 14's floor on the full field, held-out seed 11, 18 m/s, 120 s (README: NMPC 0.0071,
    PI 0.0309, ROSCO 0.0173): NMPC std at most 0.5 x PI and below ROSCO."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[2] / "benchmarks" / "turbine_equal_information.py"
    spec = importlib.util.spec_from_file_location("turbine_equal_information", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    field = bench.field_file(tmp_path / "fields", 18.0, 11, 120.0)
    std = {}
    for kind in ("pi", "rosco", "nmpc"):
        r = bench.run(bench.turbulence(kind, 18.0, 11, 120.0, field), tmp_path / kind)
        assert "error" not in r, r
        std[kind] = r["rotor_speed_std"]
    assert std["nmpc"] <= 0.5 * std["pi"], std
    assert std["nmpc"] < std["rosco"], std
