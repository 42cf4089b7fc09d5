"""The helicopter plant FMU (fmus/helicopter.py) run with fmpy."""
import numpy as np
import pytest

from cosim.models.rotorcraft import longitudinal as rc
from cosim.models.rotorcraft import plant as rp

fmpy = pytest.importorskip("fmpy")


@pytest.fixture(scope="module")
def fmu_path():
    from cosim.fmus.helicopter import build

    return build()


def _run(path, params, t_end, h, controls=None):
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    d = extract(str(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=d,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="h")
    names = ["x", "h", "vx", "vz", "theta", "q", "Omega", "P_e", "a1", "lambda_i", "P_1", "P_2",
             "T", "k_G", "trim_collective", "trim_cyclic"] + [f"der_{s}" for s in rc.STATE_NAMES]
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.setReal([vr[k] for k in params], list(params.values()))
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        rows = [fmu.getReal([vr[n] for n in names])]
        t = 0.0
        while t < t_end - 1e-9:
            if controls is not None:
                fmu.setReal([vr["collective"], vr["cyclic"]], list(controls(t)))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t += h
            rows.append(fmu.getReal([vr[n] for n in names]))
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(d, ignore_errors=True)
    return names, np.array(rows)


def test_fmu_variables_and_trimmed_hover(fmu_path):
    from fmpy import read_model_description

    md = read_model_description(str(fmu_path))
    by = {v.name: v for v in md.modelVariables}
    assert by["collective"].causality == "input" and by["cyclic"].causality == "input"
    for s in rc.STATE_NAMES:
        assert by[f"der_{s}"].causality == "output"
    for s in ("P_req", "T", "v_i", "a1", "lambda_i"):
        assert by[s].causality == "output"
    names, R = _run(fmu_path, {"failure_time": 100.0, "hover_height": 12.0}, 2.0, 0.1)
    col = dict(zip(names, R.T))
    xp, u, info = rp.hover_trim(12.0, rp.PlantParams())
    assert col["trim_collective"][0] == pytest.approx(u[0], rel=1e-12)
    # no failure: the trimmed hover holds
    assert np.max(np.abs(col["h"] - 12.0)) < 1e-4
    assert np.max(np.abs(col["Omega"] - 27.0)) < 1e-4
    assert col["k_G"][0] == pytest.approx(info["k_G"])
    assert col["T"][0] == pytest.approx(info["T"], rel=1e-6)


def test_engine_failure_response_and_derivative_outputs(fmu_path):
    params = {"failure_time": 0.0, "hover_height": 15.0, "mass": 9000.0, "oei_power": 1.4e6}
    h = 0.02
    names, R = _run(fmu_path, params, 3.0, h)
    col = dict(zip(names, R.T))
    # power falls from the hover (two engines) towards the live engine's OEI limit
    assert col["P_e"][0] > 1.5e6
    assert col["P_2"][-1] == pytest.approx(1.4e6, rel=0.02)
    assert col["P_1"][-1] < 0.01 * col["P_1"][0]
    assert col["Omega"][-1] < 0.97 * 27.0 and col["vz"][-1] < 0
    # der_<state> are the rates of the states: compare with central differences
    for s in ("vx", "vz", "h", "Omega", "P_e"):
        fd = (col[s][2:] - col[s][:-2]) / (2 * h)
        der = col[f"der_{s}"][1:-1]
        scale = max(np.max(np.abs(der)), 1e-3)
        assert np.max(np.abs(fd[5:] - der[5:])) < 0.05 * scale, s


def test_plant_differs_from_reduced_model_in_hover(fmu_path):
    """Download and ground effect change the plant's hover collective from the reduced model's;
    with both switched off the two trims coincide (drag plays no part in hover)."""
    names, R = _run(fmu_path, {"failure_time": 100.0, "download_fraction": 0.0,
                               "ground_effect": 0.0}, 0.1, 0.1)
    col = dict(zip(names, R.T))
    _, u_red, _ = rc.hover_trim(15.0)
    assert col["trim_collective"][0] == pytest.approx(u_red[0], rel=1e-9)
    names, R = _run(fmu_path, {"failure_time": 100.0}, 0.1, 0.1)
    assert dict(zip(names, R.T))["trim_collective"][0] > u_red[0] + 1e-3
