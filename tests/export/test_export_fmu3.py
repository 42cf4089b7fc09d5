"""``cosim export-fmu --fmi 3``: controllers packaged as FMI 3.0 Co-Simulation FMUs with
pythonfmu3 (``cosim.export.controller_fmu3``).  Each FMU passes fmpy's validation, runs in fmpy's
simulate_fmu with an input table giving the Python controller's commands, and in ``cosim run`` in
place of the Python controller gives its rows bit for bit under both algorithms (its outputs in
initialisation mode follow the plant's start, as the FMI 2.0 exports' do: test_initialization);
a process that ran the mix exits without heap errors under glibc's checks."""
from __future__ import annotations

import numpy as np
import pytest

from cosim.commands.cli import main
from tests.helpers import ROOT
from tests.master.test_initialization import check_exported_controller, check_lqr_fmu
from tests.run.test_exit_memory import check, check_unload_under_valgrind, run_mix

pytest.importorskip("pythonfmu3")

LQR = ROOT / "scenarios" / "pendulum_lqr.toml"
STATES = ["x", "theta1", "theta2", "v", "omega1", "omega2"]


@pytest.fixture(scope="module")
def lqr3(tmp_path_factory):
    out = tmp_path_factory.mktemp("export3") / "PendulumLQR3.fmu"
    assert main(["export-fmu", str(LQR), "--component", "ctrl", "--fmi", "3", "--out", str(out)]) == 0
    return out


def test_the_fmi3_export_is_valid_and_declared_sampled(lqr3):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    from cosim.fmi.sampling import is_sampled

    assert validate_fmu(str(lqr3)) == []
    md = read_model_description(str(lqr3))
    assert md.fmiVersion == "3.0" and md.coSimulation.canHandleVariableCommunicationStepSize
    assert [(v.name, v.causality, v.type) for v in md.modelVariables] == [
        ("time", "independent", "Float64"), *((s, "input", "Float64") for s in STATES),
        ("force", "output", "Float64")]
    assert is_sampled(lqr3)


def _python_lqr_commands(table_in: np.ndarray, h: float) -> np.ndarray:
    """The Python LQR of the scenario driven as fmpy drives a CS FMU: outputs of the inputs at
    0 after initialisation, then after each step(t_k, h) the command of the inputs at t_k."""
    import tomllib

    from cosim.core import registry

    spec = tomllib.loads(LQR.read_text())["components"]["ctrl"]
    ctrl = registry.lookup("controller", spec["controller"])("ctrl", **spec["parameters"])
    ctrl.setup(0.0)
    row = lambda k: {s: float(table_in[s][k]) for s in STATES}  # noqa: E731
    ctrl.set_inputs(row(0))
    ctrl.init_outputs(0.0)
    out = [ctrl.outputs["force"]]
    for k in range(len(table_in) - 1):
        ctrl.set_inputs(row(k))
        ctrl.step(k * h, h)
        out.append(ctrl.outputs["force"])
    ctrl.terminate()
    return np.array(out)


def test_simulate_fmu_with_inputs_gives_the_python_lqr_commands(lqr3, tmp_path):
    import fmpy

    from cosim.fmi.loading import release_python_state

    h, n = 0.01, 41
    t = np.arange(n) * h
    inputs = np.zeros(n, dtype=[("time", float)] + [(s, float) for s in STATES])
    inputs["time"] = t
    inputs["theta1"], inputs["omega2"], inputs["x"] = 0.1 * np.cos(5 * t), -0.3 * t, 0.05
    # an instance whose library gave up its unload-time double release (as cosim's loader does:
    # without it this process may abort at exit, see test_pythonfmu3_library_unloads_...)
    md = fmpy.read_model_description(str(lqr3))
    unzipped = fmpy.extract(str(lqr3), str(tmp_path / "fmu"))
    instance = fmpy.instantiate_fmu(unzipped, md, fmi_type="CoSimulation")
    release_python_state(instance)
    res = fmpy.simulate_fmu(unzipped, model_description=md, fmu_instance=instance,
                            stop_time=t[-1], output_interval=h, input=inputs)
    instance.freeInstance()
    want = _python_lqr_commands(inputs, h)
    np.testing.assert_allclose(res["time"], t, rtol=0, atol=1e-12)
    assert np.ptp(want) > 5.0            # the command follows the moving inputs
    np.testing.assert_allclose(res["force"], want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmi3_lqr_reproduces_the_python_lqr_in_cosim_run(lqr3, tmp_path, algorithm):
    """Rows and metrics within 1e-12; the command at t = 0 follows the plant's start
    (initialisation mode)."""
    check_lqr_fmu(lqr3, tmp_path, algorithm)


@pytest.mark.parametrize("name, stop", [
    ("pendulum_neural.toml", 0.3),
    pytest.param("pendulum_nmpc_adaptive.toml", 0.3, marks=pytest.mark.slow)])
def test_fmi3_adaptive_controllers_reproduce_their_python_runs(name, stop, tmp_path):
    """Neural control (learning online) and the adaptive NMPC exported with --fmi 3."""
    check_exported_controller(name, stop, tmp_path, "--fmi", "3")


def test_mixed_runs_with_the_fmi3_export_exit_cleanly(lqr3):
    """The Python LQR and its FMI 3.0 FMU in turn, 5 times in one process, under MALLOC_CHECK_=3
    (test_exit_memory's harness): exit code 0, nothing about the heap on stderr."""
    check(run_mix(5, lqr3), 5)


@pytest.mark.slow
def test_pythonfmu3_library_unloads_without_touching_freed_memory(lqr3, tmp_path):
    """pythonfmu3's export library has pythonfmu 0.7's unload-time double release of its
    interpreter state (valgrind, plain fmpy: "Invalid read ... in finalizePythonInterpreter,
    inside a block free'd by __run_exit_handlers"); cosim's loader releases it at instantiation
    (``cosim.fmi.loading.release_python_state``): under valgrind, no read of freed memory."""
    check_unload_under_valgrind(lqr3, tmp_path)


def test_without_pythonfmu3_the_cli_names_the_extra(monkeypatch, tmp_path, capsys):
    import sys

    monkeypatch.setitem(sys.modules, "pythonfmu3", None)     # import pythonfmu3 -> ImportError
    code = main(["export-fmu", str(LQR), "--component", "ctrl", "--fmi", "3",
                 "--out", str(tmp_path / "C.fmu")])
    assert code == 2
    assert capsys.readouterr().err.strip().splitlines()[-1] == (
        "cosim: error: --fmi 3 exports components with pythonfmu3, which is not installed: "
        "pip install 'cosim-adaptive[fmi3]'")
