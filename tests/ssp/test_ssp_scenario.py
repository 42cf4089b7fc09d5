"""An SSP exported from a scenario keeps the scenario (``cosim.ssp.sidecar``): ``cosim run
system.ssp`` gives the scenario run's rows and metrics with its algorithm; and OSP libcosim, run
on the same archive, reproduces them from the plant's perturbed start (the controller FMU's first
command computed in initialization mode from the plant's start values)."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.commands.cli import main
from cosim.models.pendulum import STATE_NAMES
from cosim.run.scenario_runner import run_scenario
from tests.helpers import ROOT

SCENARIO = ROOT / "scenarios" / "pendulum_lqr.toml"
STOP = "simulation.stop_time=1.0"


def export(tmp_path, *overrides) -> object:
    ssp = tmp_path / "pendulum_lqr.ssp"
    sets = sum((["--set", o] for o in (STOP, *overrides)), [])
    assert main(["export-ssp", str(SCENARIO), "--out", str(ssp), "--with-controllers", *sets]) == 0
    return ssp


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_ssp_run_gives_the_scenario_rows_and_metrics(tmp_path, algorithm):
    over = [f"simulation.algorithm='{algorithm}'"]
    ssp = export(tmp_path, *over)
    ours = run_scenario(SCENARIO, tmp_path / "scenario", [STOP, *over], plots=False)
    theirs = run_scenario(ssp, tmp_path / "ssp", plots=False)
    assert ours.ok and theirs.ok, (ours.error, theirs.error)
    assert theirs.series.keys() == ours.series.keys()
    for key in ours.series:
        np.testing.assert_allclose(theirs.series[key], ours.series[key], rtol=1e-12, atol=1e-12,
                                   err_msg=key)
    for key in ("regulation_cost", "final_state_norm", "max_force"):
        assert ours.metrics[key] is not None
        assert theirs.metrics[key] == pytest.approx(ours.metrics[key], rel=1e-12), key


def test_libcosim_on_the_exported_ssp_matches_cosim_run(tmp_path):
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimObserver import CosimObserver

    over = ["simulation.algorithm='jacobi'"]  # libcosim's fixed-step algorithm
    ssp = export(tmp_path, *over)
    ours = run_scenario(SCENARIO, tmp_path / "scenario", [STOP, *over], plots=False).series
    ex = lc.CosimExecution.from_ssp_file(str(ssp))
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    index = {s.name.decode(): s.index for s in ex.slave_infos()}
    refs = {n: {v.name.decode(): v.reference for v in ex.slave_variables(i)} for n, i in index.items()}
    states, forces = [], []
    for _ in range(len(ours["time"]) - 1):
        assert ex.step()
        states.append(obs.last_real_values(index["plant"], [refs["plant"][s] for s in STATE_NAMES]))
        forces.append(obs.last_real_values(index["ctrl"], [refs["ctrl"]["force"]])[0])
    # after libcosim's step k the plant is at t = (k + 1) h; the controller shows the command it
    # computed at t = k h (the row of k h in cosim run), the first one 29.2 N from theta1_0
    mine = np.column_stack([ours[f"plant.{s}"] for s in STATE_NAMES])
    np.testing.assert_allclose(np.array(states), mine[1:], rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(forces, ours["ctrl.force"][:-1], rtol=1e-10, atol=1e-10)
    assert forces[0] > 20.0


def test_a_plant_only_ssp_keeps_what_it_can_measure(tmp_path):
    """Without its controller the SSP keeps the metrics and outputs of the plant alone."""
    ssp = tmp_path / "plant.ssp"
    assert main(["export-ssp", str(SCENARIO), "--out", str(ssp), "--set", STOP]) == 0
    res = run_scenario(ssp, tmp_path / "run", plots=False)
    assert res.ok, res.error
    assert "regulation_cost" not in res.metrics and "ctrl.force" not in res.series
    # the uncontrolled pendulum falls from 0.1 rad: its final state is far from upright
    assert res.metrics["final_state_norm"] > 0.5
