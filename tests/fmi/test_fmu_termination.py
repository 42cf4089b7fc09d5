"""An FMU that asks to end the run (FMI 2 fmi2Discard + fmi2Terminated, FMI 3 terminateSimulation
from Model Exchange's event update; FMI 3 Co-Simulation is in test_fmu_c.py): a normal end of the
run -- exit 0, one line naming the FMU and the time, every row up to and including that time,
metrics computed.  Values are checked against closed forms (x = t) or scipy."""
from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.fmi import FMUComponent
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder
from tests.helpers import run_cli

SCENARIO = """
[simulation]
stop_time = 1.0
step = 0.1
[components.clock]
fmu = "stopper.fmu"
parameters = { stop_time = 0.35 }
[metrics]
x_max = { kind = "max", signal = "clock.x" }
"""


def test_fmi2_discard_with_terminated_status_ends_cosim_run(tmp_path, stopper_fmu):
    shutil.copy(stopper_fmu, tmp_path / "stopper.fmu")
    (tmp_path / "s.toml").write_text(SCENARIO)
    out = tmp_path / "o"
    r = run_cli("run", str(tmp_path / "s.toml"), "--out", str(out), "--quiet", "--no-plots")
    assert r.returncode == 0, r.stderr
    assert r.stderr.strip().splitlines() == [
        "cosim: FMU 'clock' requested the end of the simulation at t = 0.35 s "
        "(fmi2Discard, fmi2Terminated)"]
    rows = list(csv.DictReader(open(out / "results.csv")))
    t = np.array([float(x["time"]) for x in rows])
    np.testing.assert_allclose(t, [0.0, 0.1, 0.2, 0.3, 0.35], atol=1e-12)
    np.testing.assert_allclose([float(x["clock.x"]) for x in rows], t, atol=1e-12)  # x = t
    m = json.loads((out / "metrics.json").read_text())
    assert m["completed"] is True and m["end_time"] == pytest.approx(0.35)
    assert m["x_max"] == pytest.approx(0.35) and "terminated" in m


def test_fmi3_me_event_update_termination_between_grid_points(vanderpol_fmu):
    """stop_time = 1.23 is a time event inside the step from 1.2: the run ends exactly there, with
    a last row at 1.23 whose state matches scipy's solution."""
    plant = FMUComponent("vdp", vanderpol_fmu, parameters={"stop_time": 1.23}, rtol=1e-9)
    rec = Recorder(None, [("vdp", "x0"), ("vdp", "x1")])
    s = Master({"vdp": plant}, [], step=0.1, stop_time=3.0, observers=[rec]).run()
    assert s.error is None and s.end_time == pytest.approx(1.23)
    assert "FMU 'vdp' requested the end of the simulation at t = 1.23 s" in s.terminated
    a = rec.array()
    np.testing.assert_allclose(a[:, 0], np.r_[np.arange(13) * 0.1, 1.23], atol=1e-12)
    ref = solve_ivp(lambda _, x: [x[1], (1 - x[0] ** 2) * x[1] - x[0]], (0, 1.23), [2.0, 0.0],
                    t_eval=a[:, 0], rtol=1e-12, atol=1e-12, method="DOP853")
    np.testing.assert_allclose(a[:, 1:], ref.y.T, atol=1e-6)
