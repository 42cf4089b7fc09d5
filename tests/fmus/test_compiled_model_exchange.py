"""Model Exchange of the compiled plant FMUs (turbines, helicopter) under fmpy's CVode against
their Co-Simulation interface (which reproduces the pythonfmu twin to 1e-10,
tests/fmus/test_compiled_fmus.py) at shrinking RK4 sub-steps, and the compiled helicopter over an
open-loop continued-take-off input history against its pythonfmu twin."""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from cosim.fmi.cbuild import compiler

pytestmark = pytest.mark.skipif(compiler() is None, reason="no C compiler")

TURBINE_OUTPUTS = ["rotor_speed", "tower_top_disp", "thrust", "aero_torque",
                   "root_flap_moment_1", "elec_power", "azimuth", "gen_torque"]
#: near rated at 14 m/s from a steady inflow, inputs constant (no input interpolation enters)
TURBINE_START = {"rotor_speed_0": 1.25, "pitch_0": 0.08, "gen_torque_0": 40000.0,
                 "wind_speed": 14.0, "pitch_command": 0.08, "gen_torque_command": 41000.0}


def _relative(a, b, names):
    """Largest |a - b| over all rows, each signal scaled by its largest |b|."""
    return max(float(np.max(np.abs(a[n] - b[n])) / np.max(np.abs(b[n]))) for n in names)


def _cs(path, start, outputs, stop, internal_step, signal=None):
    return simulate_fmu(str(path), stop_time=stop, step_size=0.01, output_interval=0.01,
                        start_values={**start, "internal_step": internal_step}, output=outputs,
                        input=signal)


def _turbine_runs(turbine, start, steps):
    """CVode ME run (rtol 1e-10) and CS runs at the RK4 sub-steps ``steps`` (s), 2 s."""
    from cosim.fmus.turbine import build_compiled

    path = build_compiled(turbine)
    me = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=2.0, output_interval=0.01,
                      relative_tolerance=1e-10, start_values=start, output=TURBINE_OUTPUTS,
                      record_events=False)
    runs = [_cs(path, start, TURBINE_OUTPUTS, 2.0, h) for h in steps]
    assert all(len(r) == len(me) == 201 for r in runs)
    assert np.ptp(runs[0]["rotor_speed"]) > 1e-3 and np.ptp(runs[0]["azimuth"]) > 2.0
    return me, runs


@pytest.mark.parametrize("turbine", ["nrel5mw", "windpact15"])
def test_turbine_model_exchange_matches_cs_on_a_smooth_rhs(turbine):
    """Tower shadow off (its switch at the horizontal blade is a jump in the rhs): CVode's ME
    solution within 2e-7 of each signal's range of the CS FMU at 1 ms RK4 sub-steps.  Measured:
    the CS error at 1 ms, CS(1 ms) against CS(0.5 ms), 4.6e-10 (NREL 5-MW) and 1.4e-8 (WindPACT);
    CVode's global error at rtol 1e-10 6.4e-8 (NREL 5-MW, generator speed, against rtol 1e-12):
    2e-7 is 2.5 times their sum."""
    me, (cs,) = _turbine_runs(turbine, {**TURBINE_START, "tower_shadow": 0.0}, [1e-3])
    assert _relative(me, cs, TURBINE_OUTPUTS) <= 2e-7


def test_turbine_cs_converges_to_model_exchange_with_the_tower_shadow():
    """The default tower shadow switches on at cos(psi) < 0 (models/turbine/plant.py) with a
    small jump, where fixed-step RK4 converges slowly and irregularly: |ME - CS(h)| measured
    1.6e-6, 2.0e-6, 4.9e-7, 3.1e-7 at 2, 1, 0.5, 0.25 ms (NREL 5-MW,
    benchmarks/compiled_me_accuracy.py); CVode's step control resolves the jump.  Asked: 5e-7
    at 0.25 ms and a factor 3 from 2 ms."""
    me, (coarse, fine) = _turbine_runs("nrel5mw", TURBINE_START, [2e-3, 2.5e-4])
    e_coarse = _relative(me, coarse, TURBINE_OUTPUTS)
    e_fine = _relative(me, fine, TURBINE_OUTPUTS)
    assert e_fine <= 5e-7
    assert e_fine <= e_coarse / 3.0


@pytest.mark.parametrize("turbine", ["nrel5mw", "windpact15"])
def test_turbine_model_exchange_description_and_state_locals(turbine, tmp_path):
    """fmpy.validation passes; every hidden state is a local with its derivative; in
    Co-Simulation the derivative locals are computed when read, at the step's end state:
    der(state.azimuth) is the rotor_speed output, der(state.rotor_speed) the twin's
    der_rotor_speed (the rhs against the output function)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    from cosim.fmus.turbine import build_compiled, hidden_states

    path = build_compiled(turbine)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.modelExchange is not None and len(md.derivatives) == len(hidden_states(turbine))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path), str(tmp_path)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([vr[k] for k in TURBINE_START], list(TURBINE_START.values()))
    s.exitInitializationMode()
    for k in range(20):
        s.doStep(0.01 * k, 0.01)
    names = ["rotor_speed", "der_rotor_speed", "der(state.azimuth)", "der(state.rotor_speed)",
             "state.rotor_speed"]
    omega, der_omega, d_az, d_omega, x_omega = s.getReal([vr[n] for n in names])
    s.terminate()
    s.freeInstance()
    assert x_omega == omega and d_az == omega
    assert abs(der_omega) > 1e-4
    assert d_omega == pytest.approx(der_omega, rel=1e-12)


HELI_STATES = ["x", "h", "vx", "vz", "theta", "q", "Omega", "a1", "lambda_i", "P_1", "P_2",
               "I_gov", "P_e", "T", "k_G"]
#: the CTO scenario's mass from a 5 m hover in ground effect, engine 1 failing at 0.3 s
HELI_START = {"mass": 8600.0, "failure_time": 0.3, "hover_height": 5.0}
#: controls held above the hover trim (0.1865 rad collective at this mass)
HELI_INPUT = np.array([(0.0, 0.19, 0.004), (4.0, 0.19, 0.004)],
                      dtype=[("time", float), ("collective", float), ("cyclic", float)])


def test_helicopter_model_exchange_matches_cs_with_the_failure_as_a_time_event():
    """CVode (rtol 1e-10) on the ME interface, controls held, against the CS FMU's RK4 at 1 ms
    sub-steps (whose own error, 16/15 |CS(2 ms) - CS(1 ms)|, is about 1e-11 here): within 1e-8
    of each signal's range (measured 9.7e-10, CVode's own error: rtol 1e-12 moves it by 9.5e-10;
    benchmarks/compiled_me_accuracy.py), the failure switched at 0.3 s by the time event.
    In ME the inputs set in initialisation mode are kept (CS resets them to the trim, as the
    twin; fmpy sets them again before every CS step)."""
    from cosim.fmus.helicopter import build_compiled

    path = build_compiled()
    assert validate_fmu(str(path)) == []
    outputs = HELI_STATES + ["engine_failed"]
    me = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=4.0, output_interval=0.01,
                      relative_tolerance=1e-10, start_values=HELI_START, output=outputs,
                      record_events=False, input=HELI_INPUT)
    cs = _cs(path, HELI_START, outputs, 4.0, 1e-3, HELI_INPUT)
    # from the first step on: at t = 0 the CS outputs are those of the trim inputs (reset)
    assert _relative(me[1:], cs[1:], HELI_STATES) <= 1e-8
    # the live engine at its OEI limit, the failed one run down, the rotor drooping
    assert cs["P_1"][-1] < 1e-3 * cs["P_1"][0] and cs["Omega"][-1] < 0.99 * 27.0
    assert me["engine_failed"][29] == 0.0 and me["engine_failed"][31] == 1.0


def test_compiled_helicopter_reproduces_its_twin_over_an_open_loop_cto():
    """The helicopter_cto scenario's plant settings (mass 8600 kg, 15 m hover, failure at 0,
    internal step 0.01 s, communication step 0.05 s, 13 s) with an open-loop control history:
    trim held over the 1 s freeze, then collective raised and cyclic moving.  Compiled and
    pythonfmu FMUs in fmpy agree to 1e-10 relative on every output."""
    from cosim.fmus.helicopter import build_compiled, build_python

    t = np.arange(0.0, 13.0 + 1e-9, 0.05)
    late = t > 1.0
    collective = 0.18 + late * (0.015 * np.minimum(t - 1.0, 2.0) - 0.01 * np.sin(0.5 * (t - 1.0)))
    cyclic = late * (0.02 * np.sin(0.7 * (t - 1.0)) + 0.01)
    signal = np.array(list(zip(t, collective, cyclic)),
                      dtype=[("time", float), ("collective", float), ("cyclic", float)])
    start = {"mass": 8600.0, "hover_height": 15.0, "failure_time": 0.0, "internal_step": 0.01}
    runs = [simulate_fmu(str(path), stop_time=13.0, step_size=0.05, output_interval=0.05,
                         start_values=start, input=signal) for path in (build_compiled(), build_python())]
    names = [n for n in runs[1].dtype.names if n != "time"]
    a, b = (np.array([r[n] for n in names]) for r in runs)
    assert np.ptp(b[names.index("x")]) > 50.0 and np.ptp(b[names.index("Omega")]) > 2.0
    assert np.max(np.abs(a - b) / (1.0 + np.abs(b))) <= 1e-10


def test_scenarios_use_the_compiled_helicopter_by_default():
    from cosim.fmus import helicopter
    from cosim.scenario.build_system import plant_fmu

    assert helicopter.build() == helicopter.build_compiled()
    assert plant_fmu({"plant": "helicopter", "parameters": {}}) == helicopter.build_compiled()
    assert plant_fmu({"plant": "helicopter", "fmu_kind": "python"}) == helicopter.build_python()


def test_helicopter_model_exchange_in_cosim_with_a_collective_step():
    """cosim's own ME driver (``interface = "me"``, CVode rtol 1e-10) on the compiled
    helicopter, a collective step 0.19 -> 0.2 rad at 1 s from a source, against the CS
    interface at 1 ms sub-steps: within 1e-8 (measured 3e-10)."""
    from cosim.core.signals import Step
    from cosim.core.system import Connection
    from cosim.fmi import FMUComponent
    from cosim.fmus.helicopter import build_compiled
    from cosim.master.execution import Execution
    from cosim.master.observers import Recorder

    rows = []
    for extra, kw in (({}, {"interface": "me", "rtol": 1e-10}), ({"internal_step": 1e-3}, {})):
        plant = FMUComponent("plant", build_compiled(), parameters={**HELI_START, **extra}, **kw)
        rec = Recorder(None, [("plant", n) for n in ("Omega", "h", "P_1", "vx")])
        comps = {"plant": plant, "u": Step("u", initial=0.19, final=0.2, time=1.0)}
        done = Execution(comps, [Connection("u", "value", "plant", "collective")], step=0.01,
                         stop_time=3.0, algorithm="gauss-seidel", observers=[rec]).run()
        assert done.error is None, done.error
        rows.append(rec.array()[:, 1:])
    me, cs = rows
    assert np.ptp(cs[:, 0]) > 1.0
    assert np.max(np.abs(me - cs) / np.max(np.abs(cs), axis=0)) <= 1e-8
