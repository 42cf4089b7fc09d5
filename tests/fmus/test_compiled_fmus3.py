"""The compiled FMI 3.0 plant FMUs (``fmus/c/fmi3_shell.c``) against their FMI 2.0 compiled twins
(themselves checked against the pythonfmu FMUs in test_compiled_fmus): the same outputs through
the same FMI call sequence in fmpy (test_compiled_fmus._trajectory: start-value reads in initialisation mode, variable steps, a
tunable parameter changed mid-run, FMU state serialised and rolled back), fmpy's simulate_fmu in Co-Simulation
and Model Exchange, fmpy's validation, the same variables, and ``cosim run`` with the FMI 3.0
plant giving the FMI 2.0 plant's rows."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from cosim.fmi.cbuild import compiler
from tests.fmus.test_compiled_fmus import CASES, TOL, Driver, _module, _table, _trajectory
from tests.helpers import ROOT, run_cli

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")


def _build3(plant):
    m = _module(plant)
    return m.m.build_compiled(*m.args, fmi=3)


class Driver3(Driver):
    """fmpy FMU3Slave with values by name; the saved FMU state goes through its serialisation."""

    SLAVE, SET, GET = FMU3Slave, "setFloat64", "getFloat64"

    def instantiate(self):
        self.s.instantiate()

    def initialize(self):
        self.s.enterInitializationMode(startTime=0.0)

    def save(self):
        state = self.s.getFMUState()
        saved = self.s.serializeFMUState(state)
        self.s.freeFMUState(state)
        return saved

    def restore(self, saved):
        state = self.s.deserializeFMUState(saved)
        self.s.setFMUState(state)
        self.s.freeFMUState(state)


@pytest.mark.parametrize("plant", sorted(CASES))
def test_fmi3_plant_matches_the_fmi2_one(plant, tmp_path):
    a = _trajectory(_build3(plant), plant, tmp_path / "c3", Driver3)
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
    assert md.modelExchange is not None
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


@pytest.mark.parametrize("plant, fmi_type", [("pendulum", "ModelExchange"), ("helicopter", "ModelExchange"),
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
    from cosim.run.scenario_runner import run_scenario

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
