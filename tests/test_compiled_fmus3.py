"""The compiled FMI 3.0 plant FMUs (``fmus/c/fmi3_shell.c``) against their FMI 2.0 compiled twins
(themselves checked against the pythonfmu FMUs in test_compiled_fmus): the same outputs through
the same FMI call sequence in fmpy (start-value reads in initialisation mode, variable steps, a
tunable parameter changed mid-run, FMU state serialised and rolled back), fmpy's simulate_fmu in Co-Simulation
and Model Exchange, fmpy's validation, the same variables, and ``cosim run`` with the FMI 3.0
plant giving the FMI 2.0 plant's rows."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
from conftest import ROOT, run_cli
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu
from test_compiled_fmus import CASES, STEPS, TOL, _module, _table, _trajectory

from cosim.fmi.cbuild import compiler

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


def _build3(plant):
    m = _module(plant)
    return m.m.build_compiled(*m.args, fmi=3)


class Driver3:
    """fmpy FMU3Slave with values by name."""

    def __init__(self, path, tmp):
        self.md = read_model_description(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.s = FMU3Slave(guid=self.md.guid, unzipDirectory=extract(str(path), str(tmp)),
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="p")
        self.s.instantiate()

    def set(self, values):
        self.s.setFloat64([self.vr[n] for n in values], [float(v) for v in values.values()])

    def get(self, names):
        return np.array(self.s.getFloat64([self.vr[n] for n in names]))


def _trajectory3(path, plant, tmp):
    """test_compiled_fmus._trajectory's call sequence through the FMI 3.0 API."""
    _, start, inputs, (tunable, value) = CASES[plant]
    d = Driver3(path, tmp)
    d.s.enterInitializationMode(startTime=0.0)
    rows = [d.get(d.outputs)]
    d.set(start)
    rows.append(d.get(d.outputs))
    d.set(inputs(0))
    d.s.exitInitializationMode()
    rows.append(d.get(d.outputs))
    t, saved = 0.0, None
    for k, h in enumerate(STEPS):
        if k == 10:
            d.set({tunable: value})
        if k == 20:                         # saved as bytes: serialisation round trip
            state = d.s.getFMUState()
            saved = d.s.serializeFMUState(state)
            d.s.freeFMUState(state)
        d.set(inputs(k))
        d.s.doStep(t, h)
        t += h
        rows.append(d.get(d.outputs))
    assert d.get(["time"])[0] == pytest.approx(t, rel=1e-15)
    state = d.s.deserializeFMUState(saved)
    d.s.setFMUState(state)
    d.set(inputs(20))
    d.s.doStep(sum(STEPS[:20]), STEPS[20])
    rows.append(d.get(d.outputs))
    d.s.freeFMUState(state)
    d.s.terminate()
    d.s.freeInstance()
    return np.array(rows)


@pytest.mark.parametrize("plant", sorted(CASES))
def test_fmi3_plant_matches_the_fmi2_one(plant, tmp_path):
    a = _trajectory3(_build3(plant), plant, tmp_path / "c3")
    b = _trajectory(_module(plant).build_compiled(), plant, tmp_path / "c2")
    assert np.all(np.isfinite(b)) and np.ptp(b, axis=0).max() > 0
    assert np.max(np.abs(a - b) / (1.0 + np.abs(b))) <= TOL
    np.testing.assert_array_equal(a[-1], a[3 + 20])   # the rolled-back step repeats step 20


@pytest.mark.parametrize("plant", sorted(CASES))
def test_fmi3_plant_is_valid_and_has_the_fmi2_variables(plant):
    path = _build3(plant)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert (md.modelExchange is not None) == (plant == "pendulum")
    table3 = _table(path)
    assert table3[-1][:3] == ("time", len(table3) - 1, "independent")
    two = _table(_module(plant).build_compiled())
    assert table3[:-1] == two
    assert all(v.type in ("Float64", "String") for v in md.modelVariables)


def _inputs(plant):
    """fmpy input table of the plant's first-step inputs (held)."""
    first = CASES[plant][2](0)
    return np.array([(0.0, *first.values()), (1.0, *first.values())],
                    dtype=[("time", float)] + [(k, float) for k in first])


@pytest.mark.parametrize("plant, fmi_type", [("pendulum", "ModelExchange"),
                                             *((p, "CoSimulation") for p in sorted(CASES))])
def test_simulate_fmu_runs_the_fmi3_plant_as_the_fmi2_one(plant, fmi_type):
    kw = dict(fmi_type=fmi_type, stop_time=0.3, output_interval=0.01, relative_tolerance=1e-10,
              start_values=CASES[plant][1], input=_inputs(plant))
    a = simulate_fmu(str(_build3(plant)), **kw)
    b = simulate_fmu(str(_module(plant).build_compiled()), **kw)
    names = [n for n in b.dtype.names if n != "time"]
    a, b = np.array([a[n] for n in names]), np.array([b[n] for n in names])
    assert b.shape[1] > 20 and np.ptp(b, axis=1).max() > 0
    assert np.max(np.abs(a - b) / (1.0 + np.abs(b))) <= TOL


def _pendulum_lqr(plant: dict, stop: float = 1.0) -> dict:
    sc = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    sc["simulation"]["stop_time"] = stop
    sc["components"]["plant"] = plant
    return sc


@pytest.mark.parametrize("interface", ["cs", "me"])
def test_cosim_run_with_the_fmi3_plant_gives_the_fmi2_rows(interface, tmp_path):
    from cosim.fmus import pendulum
    from cosim.runner import run_scenario

    runs = {}
    for fmi, path in ((2, pendulum.build_compiled()), (3, pendulum.build_compiled(fmi=3))):
        spec = {"fmu": str(path), "parameters": {"theta1_0": 0.1}, "interface": interface}
        runs[fmi] = run_scenario(_pendulum_lqr(spec), tmp_path / str(fmi), plots=False)
        assert runs[fmi].ok, runs[fmi].error
    a, b = runs[3].series, runs[2].series
    assert a.keys() == b.keys() and np.ptp(b["plant.theta1"]) > 0.05
    for key in b:
        np.testing.assert_allclose(a[key], b[key], rtol=1e-10, atol=1e-12, err_msg=key)
    assert runs[3].metrics["regulation_cost"] == pytest.approx(runs[2].metrics["regulation_cost"],
                                                               rel=1e-10)


def test_cli_builds_and_exports_the_fmi3_plants(tmp_path):
    from cosim.fmus import pendulum

    built = run_cli("build-fmus", "--kind", "c", "--fmi", "3")
    assert built.returncode == 0, built.stderr
    lines = built.stdout.splitlines()
    assert f"pendulum: {pendulum.build_compiled(fmi=3)}" in lines
    assert any(line.startswith("nrel5mw: ") and "-c3-" in line for line in lines)
    out = tmp_path / "Pendulum3.fmu"
    done = run_cli("export-fmu", "--plant", "pendulum", "--fmi", "3", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.read_bytes() == pendulum.build_compiled(fmi=3).read_bytes()
    bad = run_cli("export-fmu", "--plant", "pendulum", "--fmi", "3", "--kind", "python",
                  "--out", str(tmp_path / "P.fmu"))
    assert bad.returncode == 2
    assert bad.stderr.strip().splitlines()[-1] == (
        "cosim: error: plant pendulum: the pythonfmu FMUs are FMI 2.0 only; the FMI 3.0 FMU is "
        "the compiled one (kind c)")
