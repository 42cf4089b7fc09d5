"""The pendulum FMU (fmus/pendulum_slave.py) against scipy solve_ivp of cosim.models.pendulum.dynamics,
run through fmpy's FMU2Slave directly."""
from __future__ import annotations

import math
import zipfile

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics_function
from tests.helpers.unzipped import unzipped

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

#: every test here runs on the compiled and on the pythonfmu pendulum (conftest)
pytestmark = pytest.mark.parametrize("pendulum_fmu", ["compiled", "python"], indirect=True)


class Plant:
    """Minimal fmpy driver: instantiate, set parameters/start values, step with a force."""

    def __init__(self, path, params=None, name="plant"):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.dir = unzipped(path)
        self.s = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier,
                           instanceName=name)
        self.s.instantiate()
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()
        for k, v in (params or {}).items():
            self.s.setReal([self.vr[k]], [float(v)])
        self.s.exitInitializationMode()
        self.t = 0.0

    def get(self, names):
        return np.array(self.s.getReal([self.vr[n] for n in names]))

    def step(self, h, force):
        self.s.setReal([self.vr["force"]], [float(force)])
        self.s.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.s.terminate()
        self.s.freeInstance()


def reference(x0, forces, steps, p=PendulumParams()):
    """solve_ivp (rtol 1e-10) with the force held piecewise constant; states at step ends."""
    f = dynamics_function(p)
    out, x = [], np.asarray(x0, float)
    for u, h in zip(forces, steps):
        sol = solve_ivp(lambda t, y: np.array(f(y, u)).ravel(), (0.0, h), x,
                        method="DOP853", rtol=1e-10, atol=1e-12)
        x = sol.y[:, -1]
        out.append(x)
    return np.array(out), f


def run(path, x0, forces, steps, params=None):
    plant = Plant(path, {**{f"{s}_0": v for s, v in zip(STATE_NAMES, x0)}, **(params or {})})
    try:
        traj, ders = [], []
        for u, h in zip(forces, steps):
            plant.step(h, u)
            traj.append(plant.get(STATE_NAMES))
            ders.append(plant.get([f"der_{s}" for s in STATE_NAMES]))
        return np.array(traj), np.array(ders)
    finally:
        plant.close()


X0 = [0.0, 0.1, -0.05, 0.0, 0.0, 0.0]
FORCES = [2.0 * math.sin(3.0 * k * 0.01) for k in range(50)]  # N, 0.5 s at 10 ms (theta1 -> 1.35 rad)


def test_model_description(pendulum_fmu):
    md = read_model_description(str(pendulum_fmu))
    by = {v.name: v for v in md.modelVariables}
    assert by["force"].causality == "input"
    for s in STATE_NAMES:
        assert by[s].causality == "output" and by[f"der_{s}"].causality == "output"
        assert by[f"{s}_0"].causality == "parameter"
    for name, default in PendulumParams().as_dict().items():
        assert by[name].causality == "parameter" and by[name].variability == "tunable"
        assert float(by[name].start) == default
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    assert md.coSimulation.canGetAndSetFMUstate
    names = zipfile.ZipFile(pendulum_fmu).namelist()
    if "sources/plant_casadi.c" in names:  # compiled: no Python inside
        assert not any(n.endswith(".py") for n in names)
        assert "binaries/linux64/Pendulum.so" in names
    else:
        assert "resources/cosim/models/pendulum.py" in names


def test_open_loop_matches_solve_ivp(pendulum_fmu):
    steps = [0.01] * len(FORCES)
    traj, ders = run(pendulum_fmu, X0, FORCES, steps)
    ref, f = reference(X0, FORCES, steps)
    scale = np.max(np.abs(ref), axis=0)
    err = np.max(np.abs(traj - ref), axis=0) / scale
    # RK4 at 1 ms: measured 2e-10 relative over these 0.5 s of the falling pendulum
    assert np.all(err < 2e-9), err
    # derivative outputs = f(x(t+h), u held over the step)
    der_ref = np.array([np.array(f(x, u)).ravel() for x, u in zip(traj, FORCES)])
    np.testing.assert_allclose(ders, der_ref, rtol=1e-12, atol=1e-12)


def test_rk4_fourth_order_convergence(pendulum_fmu):
    """Halving internal_step divides the error by ~16 (RK4), so the error is the integrator's."""
    steps = [0.01] * len(FORCES)
    ref, _ = reference(X0, FORCES, steps)
    errs = [np.max(np.abs(run(pendulum_fmu, X0, FORCES, steps, {"internal_step": hs})[0] - ref))
            for hs in (2e-3, 1e-3)]
    assert 12.0 < errs[0] / errs[1] < 20.0, errs


def test_variable_step_sizes(pendulum_fmu):
    steps = [0.01, 0.0037, 0.02, 0.001, 0.05, 0.0125] * 4
    forces = [1.0, -3.0, 0.5, 4.0, -1.0, 2.0] * 4
    traj, _ = run(pendulum_fmu, X0, forces, steps)
    ref, _ = reference(X0, forces, steps)
    err = np.max(np.abs(traj - ref)) / np.max(np.abs(ref))
    assert err < 2e-9, err


def test_parameters_take_effect(pendulum_fmu):
    """Joint springs/dampers and cart friction as FMU parameters change the trajectory exactly as
    the model with the same parameters predicts."""
    mism = {"k1": 3.0, "k2": 1.5, "c1": 0.2, "c2": 0.1, "cart_friction": 0.5, "m2": 0.8}
    steps = [0.01] * len(FORCES)
    forces = FORCES
    traj, _ = run(pendulum_fmu, X0, forces, steps, params=mism)
    ref, _ = reference(X0, forces, steps, PendulumParams(**mism))
    nominal, _ = reference(X0, forces, steps)
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(traj - ref)) / scale < 2e-9
    assert np.max(np.abs(traj - nominal)) / scale > 1e-3  # the mismatch is visible


def test_start_values_and_initial_derivatives(pendulum_fmu):
    x0 = [0.3, 0.02, -0.01, 0.1, 0.2, -0.3]
    plant = Plant(pendulum_fmu, {f"{s}_0": v for s, v in zip(STATE_NAMES, x0)} | {"force": 5.0})
    try:
        np.testing.assert_array_equal(plant.get(STATE_NAMES), x0)
        der = plant.get([f"der_{s}" for s in STATE_NAMES])
        np.testing.assert_allclose(der, np.array(dynamics_function()(x0, 5.0)).ravel(), rtol=1e-12)
    finally:
        plant.close()


def test_tunable_parameter_change_mid_run(pendulum_fmu):
    plant = Plant(pendulum_fmu, {"theta1_0": 0.05})
    try:
        for _ in range(10):
            plant.step(0.01, 0.0)
        x_mid = plant.get(STATE_NAMES)
        plant.s.setReal([plant.vr["k1"]], [20.0])
        for _ in range(10):
            plant.step(0.01, 0.0)
        ref, _ = reference(x_mid, [0.0] * 10, [0.01] * 10, PendulumParams(k1=20.0))
        np.testing.assert_allclose(plant.get(STATE_NAMES), ref[-1], rtol=1e-7, atol=1e-10)
    finally:
        plant.close()


def test_fmu_state_save_restore(pendulum_fmu):
    plant = Plant(pendulum_fmu, {"theta1_0": 0.1})
    try:
        for _ in range(5):
            plant.step(0.01, 1.0)
        state = plant.s.getFMUstate()
        plant.step(0.01, 3.0)
        first = plant.get(STATE_NAMES)
        plant.s.setFMUstate(state)
        plant.t -= 0.01
        np.testing.assert_array_equal(plant.get(STATE_NAMES)[:1], plant.get(["x"]))
        plant.step(0.01, 3.0)
        np.testing.assert_array_equal(plant.get(STATE_NAMES), first)
        plant.s.freeFMUstate(state)
    finally:
        plant.close()


def test_non_finite_state_is_an_error(pendulum_fmu):
    plant = Plant(pendulum_fmu, {"theta1_0": 0.1})
    try:
        plant.step(0.01, 1.0)
        good = plant.get(STATE_NAMES)
        with pytest.raises(FMICallException):
            plant.step(0.01, float("inf"))
        np.testing.assert_array_equal(plant.get(STATE_NAMES), good)  # outputs left unchanged
    finally:
        plant.s.freeInstance()


def test_two_instances_are_independent(pendulum_fmu):
    a = Plant(pendulum_fmu, {"theta1_0": 0.1}, name="a")
    b = Plant(pendulum_fmu, {"theta1_0": -0.1, "k1": 5.0}, name="b")
    try:
        for _ in range(20):
            a.step(0.01, 1.0)
            b.step(0.01, -1.0)
        ref_a, _ = reference([0, 0.1, 0, 0, 0, 0], [1.0] * 20, [0.01] * 20)
        ref_b, _ = reference([0, -0.1, 0, 0, 0, 0], [-1.0] * 20, [0.01] * 20, PendulumParams(k1=5.0))
        np.testing.assert_allclose(a.get(STATE_NAMES), ref_a[-1], rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(b.get(STATE_NAMES), ref_b[-1], rtol=1e-7, atol=1e-10)
    finally:
        a.close()
        b.close()
