"""Controllers as FMUs: ``cosim export-fmu`` packages a scenario's controller; run against the
plant FMU it was designed for -- in a plain fmpy loop and in libcosim -- it reproduces the
``cosim run`` trajectory of the same scenario with the same algorithm and step to round-off."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.commands.cli import main
from cosim.models.pendulum import STATE_NAMES
from cosim.run.scenario_runner import run_scenario
from tests.helpers.unzipped import unzipped

ROOT = Path(__file__).resolve().parents[2]
STOP, H = 1.5, 0.01
N = round(STOP / H)


class Slave:
    """Minimal fmpy FMI 2.0 CS driver."""

    def __init__(self, path, name, start=None, inputs=None):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipped(path),
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        self.set({**(start or {}), **(inputs or {})})
        self.s.exitInitializationMode()

    def get(self, names):
        return list(self.s.getReal([self.vr[n] for n in names]))

    def set(self, values):
        if values:
            self.s.setReal([self.vr[k] for k in values], [float(v) for v in values.values()])

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def fmpy_loop(plant_fmu, ctrl_fmu, plant_start, outputs, algorithm, measured=STATE_NAMES):
    """Rows (t, plant states..., ctrl outputs...) at t = 0, h, ..., the controller computing its
    command at t from the plant's outputs ``measured`` at t; ``jacobi``: the plant steps with the
    command of t - h, ``gauss-seidel``: with the command of t."""
    plant = Slave(plant_fmu, "plant", plant_start)
    y = plant.get(measured)
    ctrl = Slave(ctrl_fmu, "ctrl", inputs=dict(zip(measured, y)))
    u = ctrl.get(outputs)  # computed on leaving initialisation mode from y(0)
    n = len(STATE_NAMES)
    rows = []
    try:
        for k in range(N):
            t = k * H
            ctrl.set(dict(zip(measured, y)))
            held = u
            ctrl.s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            u = ctrl.get(outputs)
            rows.append([t] + y[:n] + u)
            plant.set(dict(zip(outputs, held if algorithm == "jacobi" else u)))
            plant.s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            y = plant.get(measured)
    finally:
        ctrl.close()
        plant.close()
    return np.array(rows)


def libcosim_run(plant_fmu, ctrl_fmu, plant_start, outputs):
    """The same loop in OSP libcosim (its fixed-step algorithm is Jacobi): rows t = h, 2h, ..."""
    lc = pytest.importorskip("libcosimpy.CosimExecution")
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ex = lc.CosimExecution.from_step_size(round(H * 1e9))
    ip = ex.add_local_slave(CosimLocalSlave(fmu_path=str(plant_fmu), instance_name="plant"))
    ic = ex.add_local_slave(CosimLocalSlave(fmu_path=str(ctrl_fmu), instance_name="ctrl"))
    rp = {v.name.decode(): v.reference for v in ex.slave_variables(ip)}
    rc = {v.name.decode(): v.reference for v in ex.slave_variables(ic)}
    for k, v in plant_start.items():
        assert ex.real_initial_value(ip, rp[k], v)
    for s in STATE_NAMES:  # the C status: 0 is success
        assert ex.connect_real_variables(ip, rp[s], ic, rc[s]) == 0
    for o in outputs:
        assert ex.connect_real_variables(ic, rc[o], ip, rp[o]) == 0
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    rows = []
    for k in range(N):
        assert ex.step(), "libcosim step failed"
        rows.append([(k + 1) * H] + obs.last_real_values(ip, [rp[s] for s in STATE_NAMES])
                    + obs.last_real_values(ic, [rc[o] for o in outputs]))
    return np.array(rows)


def cosim_rows(scenario, tmp_path, algorithm, outputs, overrides=()):
    res = run_scenario(scenario, tmp_path / algorithm, [f"simulation.algorithm='{algorithm}'",
                                                         f"simulation.stop_time={STOP}", *overrides],
                       plots=False)
    assert res.ok, res.error
    s = res.series
    cols = [s["time"]] + [s[f"plant.{n}"] for n in STATE_NAMES] + [s[f"ctrl.{o}"] for o in outputs]
    return np.column_stack(cols)


#: the compiled pendulum (conftest's pendulum_fmu)
PENDULUM_FMU = "compiled"


@pytest.fixture(scope="module")
def lqr_fmu(tmp_path_factory, pendulum_fmu):
    out = tmp_path_factory.mktemp("export") / "PendulumLQR.fmu"
    assert main(["export-fmu", str(ROOT / "scenarios/pendulum_lqr.toml"), "--component", "ctrl",
                 "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def lqr_setpoint_fmu(tmp_path_factory, pendulum_fmu):
    """The LQR moving the cart to x = 0.2 m from rest (libcosim reads the plant's outputs in
    initialisation mode, where the pendulum FMU still shows its default state, all zeros)."""
    out = tmp_path_factory.mktemp("export") / "PendulumLQRSetpoint.fmu"
    assert main(["export-fmu", str(ROOT / "scenarios/pendulum_lqr.toml"), "--component", "ctrl",
                 "--out", str(out), "--set", SETPOINT]) == 0
    return out


SETPOINT = "components.ctrl.parameters.x_ref=[0.2, 0, 0, 0, 0, 0]"


def test_exported_lqr_declares_the_controller_variables(lqr_fmu):
    md = read_model_description(str(lqr_fmu), validate=True)  # fmpy checks it against the XSD
    assert md.coSimulation.modelIdentifier == "PendulumLQR"
    assert {v.name for v in md.modelVariables if v.causality == "input"} == set(STATE_NAMES)
    assert [v.name for v in md.modelVariables if v.causality == "output"] == ["force"]


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_exported_lqr_in_fmpy_reproduces_cosim_run(lqr_fmu, pendulum_fmu, tmp_path, algorithm):
    ours = cosim_rows(ROOT / "scenarios/pendulum_lqr.toml", tmp_path, algorithm, ["force"])
    theirs = fmpy_loop(pendulum_fmu, lqr_fmu, {"theta1_0": 0.1}, ["force"], algorithm)
    np.testing.assert_allclose(theirs, ours[:-1], rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(ours[:, 7])) > 1.0  # the controller acts (force in N)


def test_exported_lqr_in_libcosim_reproduces_cosim_run(lqr_setpoint_fmu, pendulum_fmu, tmp_path):
    ours = cosim_rows(ROOT / "scenarios/pendulum_lqr.toml", tmp_path, "jacobi", ["force"],
                      [SETPOINT, "components.plant.parameters.theta1_0=0.0"])
    theirs = libcosim_run(pendulum_fmu, lqr_setpoint_fmu, {}, ["force"])
    assert 0.05 < ours[-1, 1] < 0.2  # the cart is on its way to the set-point (m)
    # plant states at t = h, 2h, ...; the controller's output after its step from t - h is the
    # command it computed at t - h
    np.testing.assert_allclose(theirs[:, :7], ours[1:, :7], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(theirs[:, 7], ours[:-1, 7], rtol=1e-12, atol=1e-12)


def test_export_refuses_an_fmu_component_and_unknown_names(tmp_path, capsys):
    sc = str(ROOT / "scenarios/pendulum_lqr.toml")
    assert main(["export-fmu", sc, "--component", "plant", "--out", str(tmp_path / "P.fmu")]) == 2
    assert "is an FMU already" in capsys.readouterr().err
    assert main(["export-fmu", sc, "--component", "nope", "--out", str(tmp_path / "P.fmu")]) == 2
    assert "no component 'nope'" in capsys.readouterr().err


def test_an_unknown_fmi_version_is_refused_in_one_line(tmp_path):
    """FMI 2 and 3 are exported (FMI 3: tests/export/test_export_fmu3.py); another version is bad input."""
    from tests.helpers import run_cli

    out = tmp_path / "Ctrl.fmu"
    done = run_cli("export-fmu", str(ROOT / "scenarios" / "pendulum_lqr.toml"), "--component",
                   "ctrl", "--out", str(out), "--fmi", "4")
    assert done.returncode == 2 and not out.exists()
    assert done.stderr.strip().splitlines() == [
        "cosim: error: argument --fmi: invalid choice: '4' (choose from '2', '3')"]
