"""Rollback: a step the FMU discards (the C test FMU refuses steps longer than max_step) is
re-run from the saved FMU state in halved steps.  The FMU integrates exactly, so the rows equal
x0 e^{-k t} whatever the sub-steps; without rollback the run fails naming the discard."""
from __future__ import annotations

import csv
import math
import shutil

import pytest

from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.isolation import ProcessComponent
from cosim.master.observers import Recorder
from tests.helpers import run_cli
from tests.helpers.faulty_fmus import faulty


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return faulty(tmp_path_factory.mktemp("faulty"))


@pytest.mark.parametrize("isolated", [False, True])
def test_discarded_steps_are_rerun_from_the_saved_state(fmu, isolated):
    plant = FMUComponent("plant", fmu, parameters={"max_step": 0.03, "k": 2.0})
    comp = ProcessComponent(plant) if isolated else plant
    rec = Recorder(None, [("plant", "x")])
    s = Execution({"plant": comp}, [], step=0.1, stop_time=1.0, observers=[rec], rollback=True).run()
    assert s.error is None, s.error
    a = rec.array()
    assert a[:, 0] == pytest.approx([0.1 * k for k in range(11)])
    assert a[:, 1] == pytest.approx([math.exp(-2.0 * t) for t in a[:, 0]], rel=1e-12)
    if not isolated:
        # 0.1 -> 2 x 0.05 -> 4 x 0.025 <= 0.03: one discard of 0.1 and two of 0.05 per step
        assert plant.rollbacks == 3 * 10


def test_without_rollback_a_discard_fails_the_run_and_with_it_the_scenario_completes(tmp_path, fmu):
    shutil.copy(fmu, tmp_path / "faulty.fmu")
    p = tmp_path / "s.toml"
    p.write_text('[simulation]\nstop_time = 1.0\nstep = 0.1\n[components.plant]\nfmu = "faulty.fmu"\n'
                 'parameters = { max_step = 0.03 }\n')
    r = run_cli("run", str(p), "--out", str(tmp_path / "a"), "--no-plots")
    assert r.returncode == 1 and "component 'plant' failed at t = 0 s" in r.stderr
    assert "discard" in r.stderr and "step larger than max_step" in r.stderr
    r = run_cli("run", str(p), "--out", str(tmp_path / "b"), "--no-plots", "--set", "simulation.rollback=true")
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(open(tmp_path / "b" / "results.csv")))[1:]
    assert [float(x[1]) for x in rows] == pytest.approx([math.exp(-float(x[0])) for x in rows], rel=1e-12)


def test_a_component_that_cannot_save_its_state_is_named(fmu):
    from cosim.core.signals import Constant

    class Refusing(Constant):
        def step(self, t, h):
            from cosim.core.errors import StepDiscarded

            raise StepDiscarded("too large")

    s = Execution({"c": Refusing("c")}, [], step=0.1, stop_time=0.2, rollback=True).run()
    assert s.error is not None and s.error.component == "c"
    assert "rollback needs a saved state" in s.error.reason
