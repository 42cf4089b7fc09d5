"""The nrel5mw_exudyn plant FMU: runs in fmpy with the nrel5mw variable names, and its steady
power, thrust and rotor speed agree with the nrel5mw plant at the same fixed inputs."""
import numpy as np
import pytest

pytest.importorskip("exudyn")

from cosim.fmus.exudyn_turbine import steady_run  # noqa: E402
from cosim.models.turbine.exudyn_nrel5mw import EXTRA_OUTPUTS  # noqa: E402
from cosim.models.turbine.plant import INPUT_NAMES, OUTPUT_NAMES  # noqa: E402


def test_variables_match_the_nrel5mw_plant():
    from fmpy import read_model_description

    from cosim.fmus.exudyn_turbine import build
    from cosim.fmus.turbine import build_nrel5mw

    names = {v.name for v in read_model_description(str(build())).modelVariables}
    # the compiled FMU's Model Exchange locals (state.<name>, der(state.<name>)) are its own
    ref = {v.name for v in read_model_description(str(build_nrel5mw())).modelVariables
           if v.causality != "local"}
    assert ref <= names
    assert set(OUTPUT_NAMES) | set(EXTRA_OUTPUTS) | set(INPUT_NAMES) <= names
    torsion = next(v for v in read_model_description(str(build())).modelVariables
                   if v.name == "blade_torsion")
    assert (torsion.causality, torsion.variability, float(torsion.start)) == ("parameter", "fixed",
                                                                               0.0)


@pytest.mark.parametrize("wind", [8.0, 15.0])
def test_steady_operation_against_nrel5mw(wind):
    from cosim.fmus.exudyn_turbine import build
    from cosim.fmus.turbine import build_nrel5mw

    flex, res = steady_run(build, wind, extra=["root_edge_moment_1"])
    rigid, _ = steady_run(build_nrel5mw, wind)
    assert flex["rotor_speed"] == pytest.approx(rigid["rotor_speed"], rel=0.03)
    assert flex["aero_power"] == pytest.approx(rigid["aero_power"], rel=0.08)
    assert flex["thrust"] == pytest.approx(rigid["thrust"], rel=0.08)
    assert flex["tower_top_disp"] == pytest.approx(rigid["tower_top_disp"], rel=0.15)
    assert np.all(np.isfinite(res["root_edge_moment_1"]))
    # gravity swings the in-plane root moment once per revolution (absent from nrel5mw)
    assert np.ptp(res["root_edge_moment_1"]) > 1e6


def test_fmu_state_restore_repeats_the_run():
    import shutil

    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.fmus.exudyn_turbine import build

    path = build()
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="a")
    out = [vr[n] for n in ("rotor_speed", "tower_top_disp", "tip_flap_disp_2")]
    try:
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.setReal([vr["settle_time"], vr["wind_speed"], vr["pitch_command"], vr["pitch_0"]],
                  [2.0, 15.0, 0.18, 0.18])
        s.exitInitializationMode()
        for k in range(10):
            s.doStep(k * 0.05, 0.05)
        state = s.getFMUstate()
        s.setReal([vr["pitch_command"]], [0.25])          # a pitch step after the save
        run = []
        for k in range(10, 20):
            s.doStep(k * 0.05, 0.05)
            run.append(s.getReal(out))
        s.setFMUstate(state)                               # restores the inputs too
        s.setReal([vr["pitch_command"]], [0.25])
        again = []
        for k in range(10, 20):
            s.doStep(k * 0.05, 0.05)
            again.append(s.getReal(out))
        s.terminate()
    finally:
        s.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    assert np.array(again) == pytest.approx(np.array(run), rel=1e-5, abs=1e-6)
    assert run[-1][0] != pytest.approx(run[0][0], rel=1e-6)     # the run did move
