"""cosim.fmus.exudyn_wrap: an exudyn model module becomes an FMI 2.0 CS FMU that fmpy runs and
that matches the analytic mass-spring solution; FMU state save/restore; bad modules refused."""
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("exudyn")

from cosim.core.errors import InputError  # noqa: E402
from cosim.fmus.exudyn_wrap import wrap_exudyn  # noqa: E402

MODULE = Path(__file__).with_name("exudyn_models") / "oscillator.py"
W = np.sqrt(800.0 / 2.0)    # rad/s, sqrt(k/m) of the module's defaults


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return wrap_exudyn(MODULE, tmp_path_factory.mktemp("wrap") / "Oscillator.fmu")


def test_free_and_forced_response_match_analytic(fmu):
    from fmpy import simulate_fmu

    r = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, output=["position"])
    assert np.abs(r["position"] - 0.1 * np.cos(W * r["time"])).max() < 1e-3
    r = simulate_fmu(str(fmu), stop_time=1.0, step_size=0.01, output=["position"],
                     start_values={"x0": 0.0, "force": 8.0})
    # x = F/k (1 - cos w t)
    assert np.abs(r["position"] - 0.01 * (1 - np.cos(W * r["time"]))).max() < 1e-4


def test_fmu_state_restore_repeats_the_run(fmu):
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="a")
    try:
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for k in range(30):
            s.doStep(k * 0.01, 0.01)
        state = s.getFMUstate()
        run = []
        for k in range(30, 50):
            s.doStep(k * 0.01, 0.01)
            run.append(s.getReal([vr["position"]])[0])
        s.setFMUstate(state)
        again = []
        for k in range(30, 50):
            s.doStep(k * 0.01, 0.01)
            again.append(s.getReal([vr["position"]])[0])
        s.terminate()
    finally:
        s.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    # not bit-exact: exudyn recomputes the initial (generalized-alpha) accelerations on restore
    assert again == pytest.approx(run, abs=1e-7)
    assert run[-1] == pytest.approx(0.1 * np.cos(W * 0.5), abs=1e-3)


def test_module_without_contract_is_an_input_error(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("INPUTS = {}\n")
    with pytest.raises(InputError, match="must define OUTPUTS, STEP, build"):
        wrap_exudyn(bad, tmp_path / "Bad.fmu")
    with pytest.raises(InputError, match="not found"):
        wrap_exudyn(tmp_path / "missing.py", tmp_path / "M.fmu")


def test_cosim_wrap_exudyn_command_builds_the_same_fmu(tmp_path):
    """``cosim wrap exudyn MODULE --out F.fmu`` (the wrap verb's exudyn engine) writes an FMU whose
    free response is the analytic one; a missing module is one line, exit 2."""
    from fmpy import simulate_fmu

    from cosim.commands.cli import main

    out = tmp_path / "Oscillator.fmu"
    assert main(["wrap", "exudyn", str(MODULE), "--out", str(out)]) == 0
    r = simulate_fmu(str(out), stop_time=0.5, step_size=0.01, output=["position"])
    assert np.abs(r["position"] - 0.1 * np.cos(W * r["time"])).max() < 1e-3
    assert main(["wrap", "exudyn", str(tmp_path / "missing.py"), "--out", str(out)]) == 2
