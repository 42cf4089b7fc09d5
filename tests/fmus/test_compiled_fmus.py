"""The compiled (C) plant FMUs against their pythonfmu twins: same model description, same
outputs to 1e-10 through the same FMI call sequence in fmpy (start-value reads in initialisation
mode, variable steps, a tunable parameter changed mid-run, FMU state rolled back), fmpy's
validation, a binary rebuilt from the FMU's own sources, and the fallback without a compiler."""
from __future__ import annotations

import logging
import shutil
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

from cosim.fmi.cbuild import compiler
from tests.helpers.libcosim_driver import one_fmu_rows

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")

#: plant -> (module, start values, input values per step, tunable changed mid-run)
CASES = {
    "pendulum": ("cosim.fmus.pendulum", {"theta1_0": 0.1, "theta2_0": -0.05, "k1": 3.0,
                                         "c2": 0.1, "cart_friction": 0.2, "internal_step": 3e-3},
                 lambda k: {"force": 4.0 * np.sin(0.3 * k)}, ("k2", 5.0)),
    # near rated at 14 m/s, started at its steady inflow, pitch commands moving, icing mid-run
    "nrel5mw": ("cosim.fmus.turbine", {"rotor_speed_0": 1.25, "pitch_0": 0.08,
                                       "gen_torque_0": 40000.0, "azimuth_0": 0.3},
                lambda k: {"wind_speed": 14.0 + np.sin(0.2 * k), "pitch_command": 0.08 + 0.01 * k,
                           "gen_torque_command": 41000.0}, ("ice", 0.5)),
    # the rotor at its start value and a pitch step, rotor speed held from step 10 on
    "windpact15": ("cosim.fmus.turbine", {"pitch_0": 0.1, "azimuth_0": 1.0},
                   lambda k: {"wind_speed": 16.0, "pitch_command": 0.1 if k < 5 else 0.2},
                   ("hold_rotor_speed", 1.0)),
    # the CTO scenario's mass from a 10 m hover, engine 1 failing at 0.1 s, collective and
    # cyclic moving (every parameter is fixed: nothing to change mid-run)
    "helicopter": ("cosim.fmus.helicopter", {"mass": 8600.0, "hover_height": 10.0,
                                             "failure_time": 0.1, "internal_step": 0.004},
                   lambda k: {"collective": 0.18 + 0.01 * np.sin(0.3 * k),
                              "cyclic": 0.002 * k}, None),
}
#: plants whose compiled FMU takes a while to build twice (the CMake rebuild)
SLOW = {"nrel5mw", "windpact15"}
STEPS = [0.01, 0.0137, 0.002, 0.025, 0.01] * 8        # s, variable communication steps
TOL = 1e-10


class _Builders:
    """build_compiled / build_python of a plant (a turbine's with its name bound)."""

    def __init__(self, module, turbine=None):
        self.m, self.args = module, (() if turbine is None else (turbine,))

    def build_compiled(self):
        return self.m.build_compiled(*self.args)

    def build_python(self):
        return self.m.build_python(*self.args)


def _module(plant):
    import importlib

    module = importlib.import_module(CASES[plant][0])
    return _Builders(module, plant if module.__name__.endswith("turbine") else None)


def _callbacks(log: list):
    """FMI callbacks whose logger appends (status, message) to ``log``.  fmpy's logger proxy
    sends every FMI 2 FMU's messages to the logger of the last callbacks it was given, for the
    whole process: these are kept for the process (``_KEPT``), so a later FMU never logs into a
    freed logger."""
    from ctypes import byref

    from fmpy.fmi2 import (
        addLoggerProxy,
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(lambda env, name, status, cat, msg: log.append((status, msg)))
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    _KEPT.append(cb)
    return cb


_KEPT: list = []


class Driver:
    """fmpy FMU2Slave with values by name (the FMI 3.0 subclass: test_compiled_fmus3)."""

    SLAVE, SET, GET = FMU2Slave, "setReal", "getReal"

    def __init__(self, path, tmp):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.s = self.SLAVE(guid=self.md.guid, unzipDirectory=extract(str(path), str(tmp)),
                            modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="p")
        self.log: list = []
        self.instantiate()

    def instantiate(self):
        self.callbacks = _callbacks(self.log)       # kept alive with the instance
        self.s.instantiate(callbacks=self.callbacks)

    def initialize(self):
        self.s.setupExperiment(startTime=0.0)
        self.s.enterInitializationMode()

    def save(self):
        return self.s.getFMUstate()

    def restore(self, saved):
        """Back to the saved state, which is freed."""
        self.s.setFMUstate(saved)
        self.s.freeFMUstate(saved)

    def set(self, values):
        getattr(self.s, self.SET)([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names):
        return np.array(getattr(self.s, self.GET)([self.vr[n] for n in names]))


def _trajectory(path, plant, tmp, driver=Driver):
    """Outputs after initialisation-mode reads and every step of the scripted call sequence."""
    _, start, inputs, change = CASES[plant]
    d = driver(path, tmp)
    d.initialize()
    rows = [d.get(d.outputs)]               # outputs of the defaults
    d.set(start)
    rows.append(d.get(d.outputs))           # outputs of the start values set so far
    d.set(inputs(0))
    d.s.exitInitializationMode()
    rows.append(d.get(d.outputs))
    t, saved = 0.0, None
    for k, h in enumerate(STEPS):
        if k == 10 and change is not None:
            d.set({change[0]: change[1]})
        if k == 20:
            saved = d.save()
        d.set(inputs(k))
        d.s.doStep(t, h)
        t += h
        rows.append(d.get(d.outputs))
    d.restore(saved)                        # back to step 20: repeat its step
    d.set(inputs(20))
    d.s.doStep(sum(STEPS[:20]), STEPS[20])
    rows.append(d.get(d.outputs))
    d.s.terminate()
    d.s.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("plant", sorted(CASES))
def test_compiled_matches_its_twin(plant, tmp_path):
    m = _module(plant)
    a = _trajectory(m.build_compiled(), plant, tmp_path / "c")
    b = _trajectory(m.build_python(), plant, tmp_path / "py")
    assert np.all(np.isfinite(b)) and np.max(np.abs(b)) > 0
    assert np.max(np.abs(a - b) / (1.0 + np.abs(b))) <= TOL
    np.testing.assert_array_equal(a[-1], a[3 + 20])   # the rolled-back step repeats step 20


def _table(path):
    md = read_model_description(str(path))
    return [(v.name, v.valueReference, v.causality, v.variability, v.initial, v.start,
             v.declaredType, v.unit, v.displayUnit) for v in md.modelVariables]


@pytest.mark.parametrize("plant", sorted(CASES))
def test_compiled_fmu_is_valid_and_has_the_twins_variables(plant):
    m = _module(plant)
    path = m.build_compiled()
    assert validate_fmu(str(path)) == []
    twin, table = _table(m.build_python()), _table(path)
    assert table[:len(twin)] == twin
    # after the twin's variables only the Model Exchange locals (hidden states, derivatives)
    assert all(row[2] == "local" and (row[0].startswith(("state.", "der("))) for row in table[len(twin):])
    names = zipfile.ZipFile(path).namelist()
    assert not any(n.endswith(".py") for n in names)
    assert "sources/buildDescription.xml" in names


@pytest.mark.parametrize("plant", [pytest.param(p, marks=pytest.mark.slow) if p in SLOW else p
                                   for p in sorted(CASES)])
def test_sources_build_the_same_binary(plant, tmp_path):
    """fmpy's CMake build of the FMU's sources/ (as on another platform) gives the same run."""
    from fmpy.build import build_platform_binary

    if shutil.which("cmake") is None:
        pytest.skip("no cmake")
    m = _module(plant)
    path = m.build_compiled()
    unzipped = tmp_path / "fmu"
    with zipfile.ZipFile(path) as z:
        z.extractall(unzipped)
    shutil.rmtree(unzipped / "binaries")
    build_dir = tmp_path / "build"
    build_dir.mkdir()
    build_platform_binary(unzipped, build_dir)
    rebuilt = tmp_path / "rebuilt.fmu"
    shutil.make_archive(str(rebuilt.with_suffix("")), "zip", unzipped)
    rebuilt.with_suffix(".zip").rename(rebuilt)
    a = _trajectory(rebuilt, plant, tmp_path / "a")
    b = _trajectory(path, plant, tmp_path / "b")
    assert np.max(np.abs(a - b) / (1.0 + np.abs(b))) <= TOL


def test_no_compiler_falls_back_to_the_twin_with_one_warning(monkeypatch, caplog):
    from cosim.fmus import compiled, pendulum

    monkeypatch.setenv("CC", "/nonexistent/cc")
    monkeypatch.setattr(compiled, "_warned", set())
    with caplog.at_level(logging.WARNING, logger="cosim"):
        first, second = pendulum.build(), pendulum.build()
    assert first == second == pendulum.build_python()
    assert [r.getMessage() for r in caplog.records].count(
        "no C compiler (gcc): plant pendulum runs as its pythonfmu FMU") == 1


def test_cli_builds_and_exports_the_compiled_fmu(tmp_path):
    from cosim.fmus import pendulum
    from tests.helpers import run_cli

    built = run_cli("build-fmus", "--kind", "c")
    assert built.returncode == 0, built.stderr
    assert f"pendulum: {pendulum.build_compiled()}" in built.stdout.splitlines()
    assert "pendulum_mujoco: no c FMU (this plant has one kind)" in built.stdout.splitlines()
    out = tmp_path / "Pendulum.fmu"
    done = run_cli("export-fmu", "--plant", "pendulum", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == pendulum.build_compiled().read_bytes()
    bad = run_cli("export-fmu", "--plant", "pendulum_mujoco", "--out", str(tmp_path / "M.fmu"))
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1] == ("cosim: error: plant pendulum_mujoco has no "
                                                   "compiled FMU; --kind python exports its pythonfmu FMU")


def test_fmu_kind_of_a_plant_component():
    from cosim.core.errors import InputError
    from cosim.fmus import pendulum, turbine
    from cosim.scenario.build_system import plant_fmu

    assert plant_fmu({"plant": "pendulum", "parameters": {}}) == pendulum.build_compiled()
    assert plant_fmu({"plant": "pendulum", "fmu_kind": "python"}) == pendulum.build_python()
    # a full-field file is a String parameter: only the pythonfmu turbine takes it
    assert plant_fmu({"plant": "nrel5mw", "parameters": {"wind_field_file": "f.npz"}}) == \
        turbine.build_python("nrel5mw")
    with pytest.raises(InputError, match="fmu_kind must be one of default, c, python, got 'cc'"):
        plant_fmu({"plant": "pendulum", "fmu_kind": "cc"})
    with pytest.raises(InputError, match="plant pendulum_mujoco has no compiled FMU"):
        plant_fmu({"plant": "pendulum_mujoco", "fmu_kind": "c"})


def test_compiled_turbine_refuses_a_wind_field_file(tmp_path):
    d = Driver(_module("nrel5mw").build_compiled(), tmp_path)
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException):
        d.s.setString([d.vr["wind_field_file"]], ["field.npz"])
    assert b"takes only" in d.log[-1][1]
    d.s.setString([d.vr["wind_field_file"]], [""])
    assert d.s.getString([d.vr["wind_field_file"]]) == [b""]


def test_compiled_pendulum_model_exchange_matches_solve_ivp():
    """The compiled pendulum's Model Exchange interface under fmpy's CVode against scipy's
    DOP853 of the same equations (cosim.models.pendulum), falling from 0.1 rad with 2 N."""
    import fmpy
    from scipy.integrate import solve_ivp

    from cosim.fmus.pendulum import build_compiled
    from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics_function

    params = {"k1": 3.0, "c2": 0.1}
    res = fmpy.simulate_fmu(str(build_compiled()), fmi_type="ModelExchange", stop_time=0.5,
                            output_interval=0.05, relative_tolerance=1e-11,
                            start_values={"theta1_0": 0.1, **params},
                            input=np.array([(0.0, 2.0), (1.0, 2.0)],
                                           dtype=[("time", float), ("force", float)]))
    f = dynamics_function(PendulumParams(**params))
    ref = solve_ivp(lambda t, y: np.array(f(y, 2.0)).ravel(), (0.0, 0.5),
                    [0.0, 0.1, 0.0, 0.0, 0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-13,
                    t_eval=res["time"])
    got = np.array([res[s] for s in STATE_NAMES])
    assert np.max(np.abs(got)) > 0.1
    assert np.max(np.abs(got - ref.y)) / np.max(np.abs(ref.y)) < 1e-7
    der = np.array([res[f"der_{s}"] for s in STATE_NAMES])
    np.testing.assert_allclose(der[:, -1], np.array(f(ref.y[:, -1], 2.0)).ravel(), rtol=1e-6)


@pytest.mark.parametrize("plant", sorted(CASES))
def test_compiled_fmu_runs_in_libcosim_as_in_fmpy(plant, tmp_path):
    _, start, inputs, _ = CASES[plant]
    path = _module(plant).build_compiled()
    h, steps = 0.01, 30
    outs, got = one_fmu_rows(path, start, inputs, steps, h)
    d = Driver(path, tmp_path)
    d.s.setupExperiment(startTime=0.0)
    d.s.enterInitializationMode()
    d.set(start)
    d.s.exitInitializationMode()
    want = []
    for k in range(steps):
        d.set(inputs(k))
        d.s.doStep(k * h, h)
        want.append(d.get(outs))
    d.s.terminate()
    d.s.freeInstance()
    want = np.array(want)
    assert np.ptp(want, axis=0).max() > 0
    # libcosim's step is 10^7 ns x 1e-9 = 0.010000000000000002 s: differences of 1e-16
    # relative, which der_gen_torque (a difference of two torques of 4e4 N m) shows at 1e-14
    scale = 1.0 + np.max(np.abs(want), axis=0)
    assert np.max(np.abs(got - want) / scale) <= 1e-12
