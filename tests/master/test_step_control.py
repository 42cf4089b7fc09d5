"""Step-size control and input extrapolation (cosim/master/step_control.py, cosim/master/extrapolation.py) on
the stiff two-mass case split across two C FMUs (tests/helpers/two_mass.py), against the monolithic
solution of scipy's solve_ivp (Radau, rtol 1e-12)."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from cosim.core.errors import InputError
from cosim.master.extrapolation import derivatives
from cosim.master.step_control import StepControl
from tests.helpers import run_cli
from tests.helpers import two_mass as tm
from tests.helpers.c_fmus import GccMissing

T = 1.0


@pytest.fixture(scope="module")
def fmu(tmp_path_factory):
    try:
        return tm.build_fmu(tmp_path_factory.mktemp("two_mass"))
    except GccMissing as exc:
        pytest.skip(str(exc))


@pytest.fixture(scope="module")
def ref():
    return tm.reference(T)


def test_extrapolation_derivatives_are_those_of_the_interpolating_polynomial():
    times = [0.1, 0.25, 0.32]  # unequal steps, newest last
    coef = np.polyfit(times, [[1.0, -2.0], [0.5, 3.0], [2.0, 0.0]], 2)  # per column
    values = [np.array([np.polyval(coef[:, j], t) for j in range(2)]) for t in times]
    d = derivatives(times, values, 2)
    t0 = times[-1]
    for j in range(2):
        assert d[0, j] == pytest.approx(np.polyval(np.polyder(coef[:, j]), t0), rel=1e-10)
        assert d[1, j] == pytest.approx(np.polyval(np.polyder(coef[:, j], 2), t0), rel=1e-10)
    assert derivatives(times[:2], values[:2], 2).shape == (1, 2)  # order drops to what is known


def test_extrapolation_makes_the_stiff_jacobi_coupling_second_order(fmu, ref):
    err = {(o, h): tm.run(fmu, h, T, ref, extrapolation=o).error for o in (0, 1) for h in (1e-3, 5e-4)}
    assert err[0, 5e-4] > 0.1  # zero-order hold: the transient's momentum error ruins the drift
    assert err[1, 1e-3] < err[0, 1e-3] / 50
    assert err[1, 1e-3] / err[1, 5e-4] == pytest.approx(4.0, rel=0.2)  # O(h^2)


def test_the_step_mean_reaches_fmus_that_cannot_interpolate_inputs(fmu, ref, monkeypatch):
    from cosim.fmi import FMUComponent

    with_derivatives = tm.run(fmu, 1e-3, T, ref, extrapolation=1).error
    monkeypatch.setattr(FMUComponent, "interpolates_inputs", property(lambda self: False))
    mean = tm.run(fmu, 1e-3, T, ref, extrapolation=1).error
    held = tm.run(fmu, 1e-3, T, ref, extrapolation=0).error
    assert mean != with_derivatives and mean < held / 50


@pytest.mark.parametrize("method", ["defect", "doubling"])
def test_error_control_beats_the_best_fixed_step_at_lower_cost(fmu, ref, method):
    fixed = min((tm.run(fmu, h, T, ref, extrapolation=o) for o in (1, 2) for h in (1e-3, 5e-4)),
                key=lambda r: r.error)
    ctl = tm.run(fmu, 1e-4, T, ref, StepControl(rtol=1e-3, atol=1e-3, method=method, max_step=0.05),
                 extrapolation=2)
    assert ctl.rejected > 0  # steps were rejected and re-run from the restored states
    assert ctl.error < fixed.error / 10 and ctl.component_steps < fixed.component_steps / 2


def test_isolated_fmus_take_part_alike(fmu, ref):
    sc = StepControl(rtol=1e-3, atol=1e-3, max_step=0.05)
    here = tm.run(fmu, 1e-4, 0.3, ref, sc, extrapolation=2)
    there = tm.run(fmu, 1e-4, 0.3, ref, sc, extrapolation=2, isolated=True)
    assert there.rejected == here.rejected > 0 and there.component_steps == here.component_steps
    assert there.error == pytest.approx(here.error, rel=1e-9)


def test_tighter_tolerance_gives_smaller_error(fmu, ref):
    errors = [tm.run(fmu, 1e-4, T, ref, StepControl(rtol=tol, atol=tol, max_step=0.05), extrapolation=2).error
              for tol in (1e-2, 1e-4)]
    assert errors[1] < errors[0] / 5


def test_python_components_without_saved_state_are_refused(fmu):
    from cosim.core.signals import Constant
    from cosim.fmi import FMUComponent
    from cosim.master.execution import Execution

    comps = {"a": FMUComponent("a", fmu), "c": Constant("c")}
    with pytest.raises(InputError, match="component 'c' .* cannot save and restore its state"):
        Execution(comps, [], step=0.01, stop_time=0.1, step_control=StepControl())
    with pytest.raises(InputError, match="needs algorithm = 'jacobi'"):
        Execution({"a": FMUComponent("a", fmu)}, [], step=0.01, stop_time=0.1, extrapolation=1,
                  algorithm="gauss-seidel")


def test_scenario_step_control_runs_and_reports_and_bad_keys_exit_2(tmp_path, fmu):
    shutil.copy(fmu, tmp_path / "m.fmu")
    conns = ", ".join(f'"{a}.{b} -> {c}.{d}"' for a, b, c, d in tm.CONNECTIONS)
    body = (f"connections = [{conns}]\n[simulation]\nstop_time = 0.5\nstep = 1e-4\nextrapolation = 2\n"
            "step_control = { CTL }\n"
            f'[components.a]\nfmu = "m.fmu"\nisolation = "none"\nparameters = {{ k_c = {tm.K}, d_c = {tm.D}, v0 = 1.0 }}\n'
            f'[components.b]\nfmu = "m.fmu"\nisolation = "none"\nparameters = {{ k_c = {tm.K}, d_c = {tm.D}, x0 = {tm.X2}, v0 = 1.0 }}\n'
            '[output]\nvariables = ["a.x", "b.x"]\n')
    p = tmp_path / "s.toml"
    p.write_text(body.replace("CTL", "rtol = 1e-3, atol = 1e-3, max_step = 0.05"))
    r = run_cli("run", str(p), "--out", str(tmp_path / "out"), "--no-plots")
    assert r.returncode == 0, r.stderr
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["step_control"]["rejected_steps"] > 0 and m["steps"] == m["step_control"]["accepted_steps"]
    rows = np.loadtxt(tmp_path / "out" / "results.csv", delimiter=",", skiprows=1)
    assert len(rows) == m["steps"] + 1 and rows[-1, 0] == pytest.approx(0.5)
    x = tm.reference(0.5)(rows[:, 0])[[0, 2]].T
    assert np.max(np.abs(rows[:, 1:3] - x)) < 1e-3
    p.write_text(body.replace("CTL", "rtol = 0"))
    r = run_cli("run", str(p), "--out", str(tmp_path / "bad"), "--no-plots")
    assert r.returncode == 2 and "simulation.step_control.rtol must be a positive number" in r.stderr
