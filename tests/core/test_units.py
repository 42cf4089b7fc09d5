"""Units: every bundled plant FMU declares a unit for every Real variable (read back with fmpy,
checked against the FMI 2.0 schema), connections are unit-checked at build time, plots and
``cosim inspect`` show units, and the plant FMUs show their real initial state in
initialisation mode (where libcosim reads it)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.commands.cli import main
from tests.helpers.unzipped import unzipped

ROOT = Path(__file__).resolve().parents[2]
PLANTS = ["pendulum", "helicopter", "nrel5mw", "windpact15", "pendulum_mujoco", "nrel5mw_exudyn"]


def plant_fmu(name: str) -> Path:
    from cosim.core import registry

    if name == "pendulum_mujoco":
        pytest.importorskip("mujoco")
    if name == "nrel5mw_exudyn":
        pytest.importorskip("exudyn")
    return Path(registry.lookup("plant", name)())


@pytest.mark.parametrize("name", PLANTS)
def test_every_plant_variable_has_a_defined_unit(name):
    md = read_model_description(str(plant_fmu(name)), validate=True)  # fmpy: XSD + rules
    defined = {u.name: u for u in md.unitDefinitions}
    reals = [v for v in md.modelVariables if v.type == "Real"]
    assert reals
    missing = [v.name for v in reals if not v.unit]
    assert missing == [], f"{name}: variables without a unit: {missing}"
    assert {v.unit for v in reals} <= set(defined)  # every unit has a <Unit> definition
    for v in reals:
        if v.displayUnit:
            assert v.displayUnit in [d.name for d in defined[v.unit].displayUnits]


def test_declared_units_are_the_physical_ones():
    """Spot checks against the models' own documentation, and the display factors."""
    md = read_model_description(str(plant_fmu("nrel5mw")))
    unit = {v.name: v.unit for v in md.modelVariables}
    assert (unit["rotor_speed"], unit["pitch"], unit["gen_torque"], unit["elec_power"],
            unit["thrust"], unit["der_rotor_speed"]) == ("rad/s", "rad", "N.m", "W", "N", "rad/s2")
    rpm = next(d for u in md.unitDefinitions if u.name == "rad/s" for d in u.displayUnits
               if d.name == "rpm")
    assert rpm.factor == pytest.approx(60 / (2 * math.pi))  # rad/s -> rpm
    base = next(u.baseUnit for u in md.unitDefinitions if u.name == "N.m")
    assert (base.kg, base.m, base.s) == (1, 2, -2)
    md = read_model_description(str(plant_fmu("pendulum")))
    v = {v.name: v for v in md.modelVariables}
    assert (v["theta1"].unit, v["theta1"].displayUnit, v["x"].unit, v["force"].unit,
            v["der_omega1"].unit) == ("rad", "deg", "m", "N", "rad/s2")


def test_inspect_prints_units(capsys):
    assert main(["inspect", str(plant_fmu("pendulum"))]) == 0
    lines = capsys.readouterr().out.splitlines()
    row = next(line for line in lines if line.startswith("theta1 "))
    assert "rad (deg)" in row.split()[4] + " " + row.split()[5]
    assert next(line for line in lines if line.startswith("force ")).split()[5] == "N"


# ------------------------------------------------------------------ connection check at build
def _scenario(tmp_path, connection, extra=""):
    text = f"""
name = "units"
connections = [{connection}]
[simulation]
stop_time = 0.02
step = 0.01
[components.plant]
plant = "pendulum"
[components.src]
source = "constant"
parameters = {{ value = 1.0 }}
{extra}
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_rad_to_metre_is_refused_with_one_line(tmp_path, capsys):
    from cosim.core.units import UnitError
    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario

    sc = load_scenario(_scenario(tmp_path, '"plant.theta1 -> plant.force"'))
    with pytest.raises(UnitError, match=r"unit 'rad' \(rad\) cannot be converted to 'N'"):
        build_system(sc)
    assert main(["run", str(_scenario(tmp_path, '"plant.theta1 -> plant.force"')),
                 "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot be converted" in err[0] and "Traceback" not in err[0]


def test_scale_mismatch_needs_a_declared_conversion(tmp_path):
    from cosim.core.component import PythonComponent
    from cosim.core.units import UnitError, connection_units
    from cosim.scenario.build_system import build_system

    class Deg(PythonComponent):
        OUTPUTS = {"angle": 0.0}
        UNITS = {"angle": "deg"}

    class Rad(PythonComponent):
        INPUTS = {"angle": 0.0}
        UNITS = {"angle": "rad"}

    with pytest.raises(UnitError, match=r"'deg' -> 'rad' needs a conversion.*factor = 0.01745"):
        connection_units(Deg("a"), "angle", Rad("b"), "angle", "connection 'a.angle -> b.angle'")
    assert connection_units(Rad("a"), "angle", Rad("b"), "angle", "c") == ("rad", "rad")
    # an undeclared unit on either end is not checked (FMUs of other exporters often have none)
    assert connection_units(PythonComponent("a"), "y", Rad("b"), "angle", "c") == ("", "rad")
    # a table with a factor is the user's conversion: accepted as declared
    from cosim.scenario.scenario_file import load_scenario

    table = '{ from = "plant.theta1", to = "plant.force", factor = 2.0 }'
    sc = load_scenario(_scenario(tmp_path, table))
    system = build_system(sc)
    assert system.connections[0].factor == 2.0
    for c in system.components.values():
        c.terminate()


def test_bundled_loops_connect_with_matching_units(tmp_path):
    """Every bundled scenario that builds still builds (LQR: model units = plant units)."""
    from cosim.core.units import column_units
    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario

    sc = load_scenario(ROOT / "scenarios/pendulum_lqr.toml")
    system = build_system(sc)
    try:
        units = column_units(system.components, ["ctrl.force", "plant.theta1", "ctrl.theta1"])
        assert units == {"ctrl.force": "N", "plant.theta1": "rad", "ctrl.theta1": "rad"}
    finally:
        for c in system.components.values():
            c.terminate()


def test_plot_labels_carry_units_and_sweep_axes_read_well():
    from cosim.core.units import label
    from cosim.run.plots import axis_label

    assert label("theta1", "rad") == "theta1 [rad]"
    assert label("ice", "1") == "ice [-]"
    assert label("y", "") == "y"
    assert axis_label("components.plant.parameters.k1") == "plant.k1"
    assert axis_label("components.ctrl.controller") == "ctrl.controller"
    assert axis_label("simulation.step") == "simulation step"


# ------------------------------------------------------------ outputs in initialisation mode
def _slave(path):
    md = read_model_description(str(path))
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped(path),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="init")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    return s, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("name, start, output", [
    ("pendulum", {"theta1_0": 0.1, "x_0": -0.2}, ["theta1", "x"]),
    ("pendulum_mujoco", {"hinge1.q_0": 0.1, "cart.q_0": -0.2}, ["hinge1.q", "cart.q"]),
])
def test_initialisation_mode_shows_the_start_state(name, start, output):
    """Outputs read between enter- and exitInitializationMode are those of the start values set
    so far (libcosim reads them there), and the same after leaving it."""
    s, vr = _slave(plant_fmu(name))
    try:
        s.enterInitializationMode()
        before = s.getReal([vr[o] for o in output])
        s.setReal([vr[k] for k in start], list(start.values()))
        during = s.getReal([vr[o] for o in output])
        s.exitInitializationMode()
        after = s.getReal([vr[o] for o in output])
    finally:
        s.terminate()
        s.freeInstance()
    assert before == [0.0, 0.0]
    np.testing.assert_allclose(during, [0.1, -0.2], rtol=0, atol=1e-15)
    assert after == during


def test_pendulum_rates_in_initialisation_mode_are_the_model_rates():
    """der_omega1 at the start state equals the model's acceleration (cosim.models.pendulum)."""
    from cosim.models.pendulum import PendulumParams, dynamics

    s, vr = _slave(plant_fmu("pendulum"))
    try:
        s.enterInitializationMode()
        s.setReal([vr["theta1_0"], vr["force"]], [0.1, 2.0])
        during = s.getReal([vr["der_v"], vr["der_omega1"], vr["der_omega2"]])
    finally:
        s.terminate()
        s.freeInstance()
    import casadi as ca

    xdot = np.array(dynamics(ca.DM([0.0, 0.1, 0, 0, 0, 0]), ca.DM([2.0]), PendulumParams())).ravel()
    np.testing.assert_allclose(during, xdot[3:], rtol=1e-12)



@pytest.mark.parametrize("scenario", ["wind_equal_information", "wind_turbulence", "wind_ecg"])
def test_turbine_sensor_and_rosco_loops_are_checked(scenario):
    """The sensors, the DISCON (ROSCO) wrapper and the wind sources declare SI units, so their
    connections are checked: their own end of each has a unit, equal to the other end's where
    that one declares its unit too."""
    from cosim.core.units import connection_units
    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario

    declared = {"TurbineSensors", "DisconController", "RoscoController", "WindTurbulence",
                "WindGust", "WindSteady", "WindFile", "FMUComponent", "TurbineNMPC"}
    system = build_system(load_scenario(ROOT / f"scenarios/{scenario}.toml"))
    comps = system.components
    try:
        checked = 0
        for c in system.connections:
            src, dst = connection_units(comps[c.src], c.src_var, comps[c.dst], c.dst_var, str(c))
            ends = [(type(comps[c.src]).__name__, src), (type(comps[c.dst]).__name__, dst)]
            assert all(unit for kind, unit in ends if kind in declared), (str(c), ends)
            if src and dst:
                assert src == dst, str(c)
                checked += 1
        assert checked >= 3
    finally:
        for c in comps.values():
            c.terminate()


def test_a_pitch_into_a_torque_input_of_discon_is_refused():
    from cosim.controllers.turbine.discon import DisconController
    from cosim.controllers.turbine.sensors import TurbineSensors
    from cosim.core.units import UnitError, connection_units

    with pytest.raises(UnitError, match="cannot be converted"):
        connection_units(TurbineSensors("s"), "pitch", DisconController.__new__(DisconController),
                         "gen_torque", "c")


@pytest.mark.parametrize("information", ["measured", "plant_states"])
def test_turbine_nmpc_units_are_the_plant_fmus(information):
    """Every input and output of the turbine NMPC has a unit, and where the plant FMU has a
    variable of the same name (read with fmpy from its model description) the units agree."""
    from cosim.controllers.turbine.nmpc import TurbineNMPC

    ctrl = TurbineNMPC("ctrl", information=information)
    md = read_model_description(str(plant_fmu("nrel5mw")))
    plant = {v.name: v.unit for v in md.modelVariables if v.type == "Real"}
    names = [*ctrl.inputs, *ctrl.outputs]
    assert all(ctrl.units.get(n) for n in names), [n for n in names if not ctrl.units.get(n)]
    shared = [n for n in names if n in plant]
    assert len(shared) >= 4
    assert {n: ctrl.units[n] for n in shared} == {n: plant[n] for n in shared}


@pytest.mark.parametrize("scenario", ["pendulum_neural", "pendulum_nmpc_adaptive"])
def test_neural_and_nmpc_loops_are_checked_on_both_ends(scenario):
    """The neural controller and the NMPC take their model's units: every connection between
    them and the plant FMU has a unit on both ends, the FMU's (read from its model description)
    equal to the controller's."""
    from cosim.core.units import connection_units
    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario

    path = ROOT / f"scenarios/{scenario}.toml"
    if not path.is_file():  # pragma: no cover
        pytest.skip(f"no scenario {scenario}")
    system = build_system(load_scenario(path))
    comps = system.components
    try:
        ends = [connection_units(comps[c.src], c.src_var, comps[c.dst], c.dst_var, str(c))
                for c in system.connections]
        assert len(ends) >= 5
        assert all(src and src == dst for src, dst in ends), ends
    finally:
        for c in comps.values():
            c.terminate()
