"""Model Exchange integration against scipy, on an FMU exported by CasADi (independent tool)."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.core.signals import Sine
from cosim.core.system import Connection, Event
from cosim.fmi import FMUComponent, FMUInputError
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder


def vdp_reference(t_grid, mu_of_t, u_of_t, x0=(2.0, 0.0)):
    def rhs(t, s):
        x, v = s
        return [v, mu_of_t(t) * (1 - x * x) * v - x + u_of_t(t)]

    sol = solve_ivp(rhs, (t_grid[0], t_grid[-1]), x0, t_eval=t_grid, rtol=1e-11, atol=1e-12,
                    max_step=0.01)
    return sol.y[0]


def run_vdp(fmu_path, stop=5.0, h=0.05, events=(), with_input=False, rtol=1e-8):
    plant = FMUComponent("plant", fmu_path, rtol=rtol)
    comps = {"plant": plant}
    conns = []
    if with_input:
        comps["u"] = Sine("u", amplitude=0.5, frequency_hz=0.2)
        conns = [Connection("u", "value", "plant", "u")]
    rec = Recorder(None, [("plant", "y")])
    s = Master(comps, conns, step=h, stop_time=stop, algorithm="gauss-seidel", events=events,
               observers=[rec]).run()
    assert s.error is None, s.error
    return rec.array()


def test_model_exchange_matches_scipy(vdp_me_fmu):
    a = run_vdp(vdp_me_fmu)
    ref = vdp_reference(a[:, 0], lambda t: 1.0, lambda t: 0.0)
    np.testing.assert_allclose(a[:, 1], ref, atol=2e-5)


def test_model_exchange_tunable_parameter_event(vdp_me_fmu):
    a = run_vdp(vdp_me_fmu, events=[Event(2.0, "plant", "mu", 3.0)])
    ref = vdp_reference(a[:, 0], lambda t: 1.0 if t < 2.0 else 3.0, lambda t: 0.0)
    np.testing.assert_allclose(a[:, 1], ref, atol=1e-4)


def test_model_exchange_with_held_input(vdp_me_fmu):
    h = 0.05
    a = run_vdp(vdp_me_fmu, h=h, with_input=True)
    # the sine is sampled at each communication point and held over the step (zero-order hold)
    u = lambda t: 0.5 * np.sin(2 * np.pi * 0.2 * (np.floor(t / h + 1e-9) * h))
    ref = vdp_reference(a[:, 0], lambda t: 1.0, u)
    np.testing.assert_allclose(a[:, 1], ref, atol=1e-4)


def test_tolerance_setting_is_used(vdp_me_fmu):
    loose = run_vdp(vdp_me_fmu, rtol=1e-2)
    tight = run_vdp(vdp_me_fmu, rtol=1e-9)
    ref = vdp_reference(tight[:, 0], lambda t: 1.0, lambda t: 0.0)
    assert np.abs(tight[:, 1] - ref).max() < np.abs(loose[:, 1] - ref).max()


def test_unknown_and_wrongly_typed_variables_are_named(vdp_me_fmu):
    with pytest.raises(FMUInputError, match="has no variable 'muu'.*did you mean 'mu'"):
        FMUComponent("plant", vdp_me_fmu, parameters={"muu": 1.0})
    with pytest.raises(FMUInputError, match="'mu' expects a number"):
        FMUComponent("plant", vdp_me_fmu, parameters={"mu": "fast"})
    with pytest.raises(FMUInputError, match="causality 'output' and cannot be set"):
        FMUComponent("plant", vdp_me_fmu, parameters={"y": 1.0})
    with pytest.raises(FMUInputError, match="no Co-Simulation interface"):
        FMUComponent("plant", vdp_me_fmu, interface="cs")
