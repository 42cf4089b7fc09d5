"""FMI 3.0 Co-Simulation event mode with early return (cosim/fmi/cosimulation.py): an FMU that
declares hasEventMode is instantiated with eventModeUsed and earlyReturnAllowed; a doStep that
returns early at an event is continued to the communication point after the event is handled in
event mode.  The FMU is tests/helpers/fmu_sources/ball_cs3.c (a bouncing ball with exact parabolas, which
bounces in event mode when the importer uses it and inside doStep otherwise); the reference is
the analytic bounce sequence (c_fmus.ball_reference)."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.fmi import FMUComponent
from cosim.master.execution import Execution
from cosim.master.observers import Recorder
from tests.helpers import c_fmus

T, H0, E = 3.0, 1.0, 0.8


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    return c_fmus.built(tmp_path_factory, c_fmus.build, model="ball_cs3")


def test_bounces_are_handled_in_event_mode_and_match_the_analytic_ball(fmu):
    ball = FMUComponent("ball", fmu)
    rec = Recorder(None, [("ball", "h"), ("ball", "v"), ("ball", "bounces_by_importer")])
    summary = Execution({"ball": ball}, [], step=0.05, stop_time=T, observers=[rec]).run()
    assert summary.error is None, summary.error
    rows = rec.array()
    bounces, _, state = c_fmus.ball_reference(T, H0, lambda t: E)
    expected = np.array([state(t) for t in rows[:, 0]])
    assert np.max(np.abs(rows[:, 1:3] - expected)) < 1e-9
    n = int(np.sum(bounces <= T))
    assert rows[-1, 3] == n and n >= 5  # every bounce was done by the importer, in event mode


def test_without_event_mode_the_fmu_bounces_inside_its_step(fmu, monkeypatch):
    import cosim.fmi.fmu_component as component
    import cosim.fmi.loading as loading

    monkeypatch.setattr(component, "uses_event_mode", lambda md: False)  # the driver
    monkeypatch.setattr(loading, "uses_event_mode", lambda md: False)  # the instantiation
    ball = FMUComponent("ball", fmu)
    rec = Recorder(None, [("ball", "h"), ("ball", "bounces_by_importer")])
    assert Execution({"ball": ball}, [], step=0.05, stop_time=T, observers=[rec]).run().error is None
    rows = rec.array()
    _, _, state = c_fmus.ball_reference(T, H0, lambda t: E)
    assert np.max(np.abs(rows[:, 1] - [state(t)[0] for t in rows[:, 0]])) < 1e-9
    assert rows[-1, 2] == 0
