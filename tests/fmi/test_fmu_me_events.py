"""Model Exchange with a discrete input, state events and time events, on a C thermostat FMU
(tests/helpers/fmu_sources/thermostat.c) that refuses its discrete input outside event mode: checked
against the closed-form piecewise-exponential solution and against fmpy on the same FMU."""
from __future__ import annotations

import math

import numpy as np

from cosim.core.signals import Step
from cosim.core.system import Connection
from cosim.fmi import FMUComponent
from cosim.master.execution import Execution as Master
from cosim.master.observers import Recorder

K, T_AMB, P_UNIT, T_LOW, T_HIGH, PERIOD, T0 = 0.5, 10.0, 2.0, 19.0, 21.0, 0.3, 20.0
RTOL = 1e-8


def exact(grid, level_of_t, t_change):
    """(T, heater) on the grid: T(s) = Teq + (T - Teq) e^{-K (s - t)} between events, the heater
    switching where T reaches T_low (on) or T_high (off), the level changing at t_change."""
    t, T, heater = 0.0, T0, T0 < T_LOW
    out = []
    for g in grid:
        while True:
            teq = T_AMB + (heater * level_of_t(t) * P_UNIT) / K
            target = T_HIGH if heater else T_LOW
            ratio = (target - teq) / (T - teq)
            t_switch = t - math.log(ratio) / K if 0 < ratio < 1 else math.inf
            t_next = min(t_switch, t_change if t < t_change else math.inf)
            if t_next > g:
                break
            T, t = teq + (T - teq) * math.exp(-K * (t_next - t)), t_next
            if t_next == t_switch:
                heater = not heater
        teq = T_AMB + (heater * level_of_t(t) * P_UNIT) / K
        out.append((teq + (T - teq) * math.exp(-K * (g - t)), heater))
    return np.array(out)


def test_discrete_input_state_and_time_events_match_exact_and_fmpy(thermostat_fmu):
    from fmpy import simulate_fmu

    stop, h, t_change = 6.0, 0.05, 2.0
    level = Step("level", initial=3.0, final=4.0, time=t_change)
    plant = FMUComponent("plant", thermostat_fmu, rtol=RTOL)
    rec = Recorder(None, [("plant", "T"), ("plant", "heater"), ("plant", "count")])
    s = Master({"level": level, "plant": plant}, [Connection("level", "value", "plant", "level")],
               step=h, stop_time=stop, algorithm="gauss-seidel", observers=[rec]).run()
    assert s.error is None, s.error  # the FMU refuses `level` outside event mode
    a = rec.array()
    ref = exact(a[:, 0], lambda t: 3 if t < t_change else 4, t_change)
    assert ref[:, 1].sum() > 10 and (np.diff(ref[:, 1]) != 0).sum() >= 4  # several switchings
    err_cosim = np.abs(a[:, 1] - ref[:, 0]).max()
    np.testing.assert_array_equal(a[:, 2], ref[:, 1])
    np.testing.assert_array_equal(a[:, 3], np.floor(a[:, 0] / PERIOD + 1e-9))  # time events

    signal = np.array([(0.0, 3), (t_change, 3), (t_change, 4), (stop, 4)],
                      dtype=[("time", float), ("level", np.int32)])
    # fmpy sets discrete inputs from CVODE's root function too (continuous-time mode): not strict
    r = simulate_fmu(str(thermostat_fmu), stop_time=stop, output_interval=h, relative_tolerance=RTOL,
                     input=signal, output=["T", "count"], record_events=False,
                     start_values={"strict": False})
    ref_f = exact(r["time"], lambda t: 3 if t < t_change else 4, t_change)
    err_fmpy = np.abs(r["T"] - ref_f[:, 0]).max()
    assert err_cosim < 1e-5 and err_cosim <= 2 * err_fmpy, (err_cosim, err_fmpy)
    np.testing.assert_array_equal(r["count"], a[:, 3])
