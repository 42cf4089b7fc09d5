"""Initialization as FMI describes it (``cosim.master.initialization``): connected values settle at t0
while the FMUs are in initialization mode, so a controller packaged as an FMU by ``cosim
export-fmu`` gives in ``cosim run`` the rows of the Python controller it packages, bit for bit,
under both algorithms; an algebraic loop settles at its analytic fixed point, or fails with an
error naming the loop."""
from __future__ import annotations

import tomllib

import numpy as np
import pytest

from cosim.commands.cli import main
from cosim.core.component import PythonComponent
from cosim.core.system import Connection
from cosim.master.execution import Execution
from cosim.master.initialization import MAX_SWEEPS, InitializationError
from cosim.run.scenario_runner import run_scenario
from tests.helpers import ROOT

STOP = 1.0  # s


@pytest.fixture(scope="module")
def lqr_fmu(tmp_path_factory):
    out = tmp_path_factory.mktemp("export") / "PendulumLQR.fmu"
    assert main(["export-fmu", str(ROOT / "scenarios/pendulum_lqr.toml"), "--component", "ctrl",
                 "--out", str(out)]) == 0
    return out


def pendulum(algorithm: str, ctrl: dict | None = None) -> dict:
    sc = tomllib.loads((ROOT / "scenarios" / "pendulum_lqr.toml").read_text())
    sc["simulation"].update(stop_time=STOP, algorithm=algorithm)
    if ctrl is not None:
        sc["components"]["ctrl"] = ctrl
    return sc


def table(res) -> np.ndarray:
    cols = ["time", *res.series.keys() - {"time"}]
    return np.column_stack([res.series[c] for c in sorted(cols)])


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_exported_lqr_fmu_reproduces_the_python_lqr(lqr_fmu, tmp_path, algorithm):
    check_lqr_fmu(lqr_fmu, tmp_path, algorithm)


def check_lqr_fmu(lqr_fmu, tmp_path, algorithm: str) -> None:
    """The exported LQR (FMI 2.0 here, 3.0 in test_export_fmu3) in cosim run: the Python LQR's
    rows and metrics."""
    ours = run_scenario(pendulum(algorithm), tmp_path / "py", plots=False)
    fmu = run_scenario(pendulum(algorithm, {"fmu": str(lqr_fmu)}), tmp_path / "fmu", plots=False)
    assert ours.ok and fmu.ok, (ours.error, fmu.error)
    assert ours.series.keys() == fmu.series.keys()
    np.testing.assert_allclose(table(fmu), table(ours), rtol=1e-12, atol=1e-12)
    for key in ("regulation_cost", "final_state_norm", "max_force"):
        assert fmu.metrics[key] == pytest.approx(ours.metrics[key], rel=1e-12)
    # the command at t = 0 is computed from the plant's start (theta1_0 = 0.1 rad), not from the
    # FMU's default inputs (0): u = -K x0 of the LQR, 29.2 N
    assert fmu.series["ctrl.force"][0] == ours.series["ctrl.force"][0] > 20.0


class Affine(PythonComponent):
    """y = gain * u + bias, computed from the input at t (direct feedthrough)."""

    INPUTS = {"u": 0.0}
    OUTPUTS = {"y": 0.0}
    PARAMETERS = {"gain": 1.0, "bias": 0.0}

    def init_outputs(self, t0: float) -> None:
        self.outputs["y"] = self.p("gain") * self.inputs["u"] + self.p("bias")

    def step(self, t: float, h: float) -> None:
        self.init_outputs(t)


def loop(gain_a: float, gain_b: float):
    a, b = Affine("a", gain=gain_a, bias=1.0), Affine("b", gain=gain_b)
    conns = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    return Execution({"a": a, "b": b}, conns, step=0.1, stop_time=0.2, algorithm="jacobi"), a, b


def test_an_algebraic_loop_settles_at_its_fixed_point():
    # y_a = 0.5 y_b + 1, y_b = 0.5 y_a: y_a = 4/3, y_b = 2/3
    execution, a, b = loop(0.5, 0.5)
    execution.algorithm.initialize(0.0)
    assert a.outputs["y"] == pytest.approx(4 / 3, rel=1e-11)
    assert b.outputs["y"] == pytest.approx(2 / 3, rel=1e-11)


def test_a_diverging_loop_is_an_error_naming_it():
    execution, _, _ = loop(2.0, 1.0)  # y_a = 2 y_b + 1, y_b = y_a: no fixed point is reached
    summary = execution.run()
    assert isinstance(summary.error, InitializationError)
    text = str(summary.error)
    assert "the loop a -> b -> a" in text and f"{MAX_SWEEPS} passes" in text
    assert summary.error.phase == "setup"


def single_system(name: str, folder, stop: float) -> dict:
    """The scenario without its [procedure] (one system, as export-fmu takes it), shortened."""
    sc = tomllib.loads((ROOT / "scenarios" / name).read_text())
    sc.pop("procedure", None)
    sc["simulation"]["stop_time"] = stop
    return sc


def numeric(res) -> dict:
    """The result columns but wall-clock timings (``*_ms``), which no two runs share."""
    return {k: v for k, v in res.series.items() if not k.endswith("_ms")}


@pytest.mark.parametrize("name, stop", [
    ("pendulum_neural.toml", 0.3),
    pytest.param("pendulum_nmpc_adaptive.toml", 0.3, marks=pytest.mark.slow)])
def test_exported_adaptive_controllers_reproduce_their_python_runs(name, stop, tmp_path):
    """Neural control (learning online) and the adaptive NMPC, each exported as an FMU and run
    by cosim run in place of the Python controller: every row and metric as the Python run's."""
    check_exported_controller(name, stop, tmp_path)


def check_exported_controller(name: str, stop: float, tmp_path, *export_args: str) -> None:
    """``export-fmu`` (with ``export_args``, e.g. ``--fmi 3``) of the scenario's controller, run
    in its place under both algorithms: every row as the Python run's within 1e-12."""
    from cosim.core import toml_writer as tomlwrite

    sc = single_system(name, tmp_path, stop)
    src = tmp_path / name
    src.write_text(tomlwrite.dumps(sc))
    fmu = tmp_path / "Ctrl.fmu"
    assert main(["export-fmu", str(src), "--component", "ctrl", "--out", str(fmu), *export_args]) == 0
    for algorithm in ("jacobi", "gauss-seidel"):
        sc["simulation"]["algorithm"] = algorithm
        ours = run_scenario(sc, tmp_path / f"py-{algorithm}", plots=False)
        with_fmu = {**sc, "components": {**sc["components"], "ctrl": {"fmu": str(fmu)}}}
        theirs = run_scenario(with_fmu, tmp_path / f"fmu-{algorithm}", plots=False)
        assert ours.ok and theirs.ok, (ours.error, theirs.error)
        a, b = numeric(ours), numeric(theirs)
        assert a.keys() == b.keys() and len(a) > 8
        for key in a:
            np.testing.assert_allclose(b[key], a[key], rtol=1e-12, atol=1e-12, err_msg=f"{algorithm} {key}")
