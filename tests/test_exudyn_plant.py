"""The nrel5mw_exudyn plant FMU: runs in fmpy with the nrel5mw variable names, and its steady
power, thrust and rotor speed agree with the nrel5mw plant at the same fixed inputs."""
import numpy as np
import pytest

pytest.importorskip("exudyn")

from cosim.models.turbine.exudyn_nrel5mw import EXTRA_OUTPUTS  # noqa: E402
from cosim.fmus.exudyn_turbine import steady_run  # noqa: E402
from cosim.models.turbine.plant import INPUT_NAMES, OUTPUT_NAMES  # noqa: E402



def test_variables_match_the_nrel5mw_plant():
    from fmpy import read_model_description

    from cosim.fmus.exudyn_turbine import build
    from cosim.fmus.turbine import build_nrel5mw

    names = {v.name for v in read_model_description(str(build())).modelVariables}
    ref = {v.name for v in read_model_description(str(build_nrel5mw())).modelVariables}
    assert ref <= names
    assert set(OUTPUT_NAMES) | set(EXTRA_OUTPUTS) | set(INPUT_NAMES) <= names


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
