"""The pendulum FMU (compiled and pythonfmu) gives the same open-loop trajectory in fmpy (FMU2Slave) and in OSP libcosim
(libcosimpy), and both agree with scipy solve_ivp."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from cosim.models.pendulum import STATE_NAMES, PendulumParams

try:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
except ImportError as exc:  # pragma: no cover - depends on the optional test extra
    pytest.skip(f"libcosimpy is not importable ({exc}); install the 'test' extra",
                allow_module_level=True)

from tests.fmus.test_pendulum_fmu import Plant, reference  # noqa: E402

H = 0.01  # s, communication step
FORCES = [3.0 * math.sin(4.0 * k * H) - 1.0 for k in range(40)]  # N
START = {"theta1_0": 0.08, "theta2_0": -0.03, "v_0": 0.1}
MISMATCH = {"k1": 2.0, "c2": 0.05, "cart_friction": 0.3}


#: every test here runs on the compiled and on the pythonfmu pendulum (conftest)
pytestmark = pytest.mark.parametrize("pendulum_fmu", ["compiled", "python"], indirect=True)


def run_fmpy(path):
    plant = Plant(path, {**START, **MISMATCH})
    try:
        out = []
        for u in FORCES:
            plant.step(H, u)
            out.append(plant.get(STATE_NAMES))
        return np.array(out)
    finally:
        plant.close()


def run_libcosim(path):
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_step_size(round(H * 1e9))  # ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(path), instance_name="plant"))
    assert index >= 0, "libcosim could not load the pendulum FMU"
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    for name, value in {**START, **MISMATCH}.items():
        assert execution.real_initial_value(index, refs[name], value)
    state_refs = [refs[n] for n in STATE_NAMES]
    out = []
    for u in FORCES:
        assert override.slave_real_values(index, [refs["force"]], [u])
        assert execution.step(), "libcosim step failed"
        out.append(observer.last_real_values(index, state_refs))
    return np.array(out)


def test_fmpy_and_libcosim_agree(pendulum_fmu):
    a = run_fmpy(pendulum_fmu)
    b = run_libcosim(pendulum_fmu)
    assert a.shape == b.shape == (len(FORCES), 6)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-14)  # same code, same inputs
    x0 = [0.0, START["theta1_0"], START["theta2_0"], START["v_0"], 0.0, 0.0]
    ref, _ = reference(x0, FORCES, [H] * len(FORCES), PendulumParams(**MISMATCH))
    assert np.max(np.abs(b - ref)) / np.max(np.abs(ref)) < 2e-9


def test_cosim_master_and_libcosim_agree(pendulum_fmu, tmp_path):
    """The same open-loop experiment through cosim's own master (force from a table source)."""
    from cosim.core.signals import Table
    from cosim.core.system import Connection
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution as Master
    from cosim.master.observers import Recorder

    table = tmp_path / "forces.csv"
    table.write_text("time,force\n" + "".join(f"{k * H!r},{u!r}\n" for k, u in enumerate(FORCES)))
    plant = FMUComponent("plant", pendulum_fmu, parameters={**START, **MISMATCH})
    src = Table("src", file=str(table))
    rec = Recorder(None, [("plant", n) for n in STATE_NAMES])
    s = Master({"src": src, "plant": plant}, [Connection("src", "force", "plant", "force")],
               step=H, stop_time=len(FORCES) * H, algorithm="gauss-seidel", observers=[rec]).run()
    assert s.error is None
    ours = rec.array()[1:, 1:]  # rows at t = H, 2H, ...
    np.testing.assert_allclose(ours, run_libcosim(pendulum_fmu), rtol=1e-12, atol=1e-14)



def test_closed_loop_started_off_rest_matches_cosim_run(pendulum_fmu, tmp_path):
    """``scenarios/pendulum_lqr.toml`` (the pendulum 0.1 rad off upright, LQR exported as an
    FMU) as an SSP in libcosim: libcosim sets the start values from the parameter set in
    initialisation mode and reads the plant's outputs there to initialise the controller, so the
    plant must show its start state in that mode (it showed zeros before: theta1 then differed
    by 0.013 rad).  Same algorithm (jacobi) and step: the trajectories agree to round-off."""
    from cosim.commands.cli import main
    from cosim.run.scenario_runner import run_scenario

    scenario = Path(__file__).resolve().parents[2] / "scenarios/pendulum_lqr.toml"
    over = ["simulation.stop_time=0.3", "simulation.algorithm='jacobi'"]
    ssp = tmp_path / "loop.ssp"
    assert main(["export-ssp", str(scenario), "--out", str(ssp), "--with-controllers",
                 *sum((["--set", o] for o in over), [])]) == 0
    res = run_scenario(scenario, tmp_path / "run", over, plots=False)
    assert res.ok, res.error
    log_output_level(CosimLogLevel.WARNING)
    execution = CosimExecution.from_ssp_file(str(ssp))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    plant = {v.name.decode(): v.reference for v in execution.slave_variables(index["plant"])}
    ctrl = {v.name.decode(): v.reference for v in execution.slave_variables(index["ctrl"])}
    rows = []
    for _ in range(len(res.series["time"]) - 1):
        assert execution.step(), "libcosim step failed"
        rows.append(observer.last_real_values(index["plant"], [plant[n] for n in STATE_NAMES])
                    + observer.last_real_values(index["ctrl"], [ctrl["force"]]))
    rows = np.array(rows)
    ours = np.column_stack([res.series[f"plant.{n}"] for n in STATE_NAMES])
    assert ours[0, 1] == 0.1 and abs(res.series["ctrl.force"][0]) > 1.0  # off rest; LQR acts
    # an FMU's outputs after the step from t are ours at t + h; the controller's, its command at t
    np.testing.assert_allclose(rows[:, :6], ours[1:], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rows[:, 6], res.series["ctrl.force"][:-1], rtol=1e-12, atol=1e-12)
