"""The comprehensive turbine plant: structural frequencies vs REFERENCES, the FMU against direct
integration of the same physics, tunable icing, rotor-speed hold and FMU state save/restore."""
import shutil

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cosim.models.turbine.params import RPM, nrel5mw, windpact15
from cosim.models.turbine.plant import INPUT_NAMES, OUTPUT_NAMES, PlantModel
from cosim.models.turbine.structure import structural_frequencies


@pytest.fixture(scope="module")
def plant():
    return PlantModel(nrel5mw())


def _jacobian_frequencies(m, rotor_speed):
    """|lambda| / 2 pi (Hz) of the oscillatory eigenvalues of the plant Jacobian with negligible
    air density (structure only)."""
    u = np.array([10.0, 0.0, 0.0])
    q = np.array([0.0, 0.0, 0.0, 0.0, 1e-9])
    x = m.initial_state(u, q, rotor_speed, 0.0, 0.0, steady=False)
    xs = ca.MX.sym("x", m.nx)
    J = np.array(ca.Function("J", [xs], [ca.jacobian(m.rhs(xs, u, q), xs)])(x))
    ev = np.linalg.eigvals(J)
    osc = ev[np.abs(ev.imag) > 1e-6]
    return np.unique(np.round(np.abs(osc) / (2 * np.pi), 5))


@pytest.mark.parametrize("params", [nrel5mw, windpact15])
def test_structural_frequencies(params):
    p = params()
    m = PlantModel(p)
    f = _jacobian_frequencies(m, 0.0)
    ref = structural_frequencies(p)
    # tower fore-aft: REFERENCES sec. 3 (0.324 Hz 5-MW, 0.405 Hz WindPACT)
    assert np.min(np.abs(f - p.tower_freq)) < 2e-3
    assert ref["tower"] == pytest.approx(p.tower_freq, rel=1e-6)
    # free-free drive-train torsion sqrt(K (1/J_r + 1/(N^2 J_g))) (5-MW: 2.22 Hz)
    w_dt = np.sqrt(p.shaft_stiffness * (1 / p.rotor_inertia + 1 / (p.gear_ratio ** 2 * p.gen_inertia)))
    assert np.min(np.abs(f - w_dt / (2 * np.pi))) < 1e-3
    # pitch actuator natural frequency (73.469 rad^2/s^2 -> 1.364 Hz)
    assert np.min(np.abs(f - np.sqrt(73.469) / (2 * np.pi))) < 1e-3
    # blade flap modes (asymmetric ones uncoupled from the tower)
    assert np.min(np.abs(f - ref["flap_asym"])) < 2e-3


def test_flap_frequency_and_blade_mass_vs_report():
    """Jonkman 2009: blade mass 17,740 kg; 1st flap 0.6664 Hz (FAST) / 0.6993 Hz (ADAMS); the
    Campbell diagram shows about 0.73 Hz at 12.1 rpm."""
    p = nrel5mw()
    assert p.blade_mass == pytest.approx(17_740.0, rel=0.02)
    f0 = structural_frequencies(p)["flap_asym"]
    assert 0.66 < f0 < 0.70
    assert structural_frequencies(p, 12.1 * RPM)["flap_asym"] == pytest.approx(0.73, abs=0.02)
    assert structural_frequencies(p)["drivetrain"] == pytest.approx(2.22, abs=0.01)


def test_rated_equilibrium_outputs(plant):
    u = np.array([11.4, 0.0, 43_093.55])
    q = np.array([0.0, 0.0, 0.0, 0.0, 1.225])
    x = plant.initial_state(u, q, 12.1 * RPM, 0.0, 43_093.55)
    y = dict(zip(OUTPUT_NAMES, np.array(plant.outputs(x, u, q)).ravel()))
    assert y["aero_torque"] == pytest.approx(43_093.55 * 97, rel=0.03)     # ~4.18 MN m
    assert y["elec_power"] == pytest.approx(5.0e6, rel=1e-3)
    # static equilibrium: no acceleration of tower or blades, inflow at its fixed point
    assert abs(y["tower_top_acc"]) < 1e-6
    xdot = np.array(plant.rhs(x, u, q)).ravel()
    assert np.max(np.abs(xdot[15:])) < 1e-4
    assert y["root_flap_moment_1"] == pytest.approx(y["root_flap_moment_2"], rel=1e-6)


def test_loads_vary_with_azimuth_shear_and_shadow(plant):
    """Shear and tower shadow make the blade-1 root moment depend on azimuth (up > down)."""
    u = np.array([11.0, 0.0, 40_000.0])

    def moment(psi, shear, shadow):
        q = np.array([0.0, 0.0, shear, shadow, 1.225])
        x = plant.initial_state(u, q, 11.0 * RPM, 0.0, 40_000.0, azimuth=psi)
        return dict(zip(OUTPUT_NAMES, np.array(plant.outputs(x, u, q)).ravel()))["root_flap_moment_1"]

    up, down = moment(0.0, 0.2, 0.0), moment(np.pi, 0.2, 0.0)
    assert up > 1.05 * down
    assert moment(np.pi, 0.2, 1.0) < down                  # shadow deficit in front of the tower
    assert moment(0.0, 0.0, 0.0) == pytest.approx(moment(np.pi, 0.0, 0.0), rel=1e-6)


def test_derivative_outputs_and_pitch_rate_limit(plant):
    u = np.array([15.0, 0.5, 30_000.0])        # a large pitch step from 0.05 rad
    q = np.array([0.0, 0.0, 0.2, 1.0, 1.225])
    x = plant.initial_state(u, q, 1.3, 0.05, 40_000.0)
    y = dict(zip(OUTPUT_NAMES, np.array(plant.outputs(x, u, q)).ravel()))
    xdot = np.array(plant.rhs(x, u, q)).ravel()
    assert y["der_rotor_speed"] == pytest.approx(xdot[1]) and y["rotor_speed_rate"] == y["der_rotor_speed"]
    assert y["der_pitch_rate"] == pytest.approx(xdot[7])
    assert y["der_gen_torque"] == pytest.approx((30_000.0 - 40_000.0) / 0.02)
    step = plant.stepper(2)
    rates = []
    for _ in range(60):
        x, yk = step(x, u, q, 0.05)
        rates.append(dict(zip(OUTPUT_NAMES, np.array(yk).ravel()))["pitch_rate"])
    rates = np.array(rates)
    assert np.max(rates) <= 8 * np.pi / 180 + 1e-9          # Jonkman Table 7-2: 8 deg/s
    assert np.max(rates) > 0.95 * 8 * np.pi / 180            # and the limit is reached


# --- through the FMU -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fmu():
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    from cosim.fmus.turbine import build

    path = build("nrel5mw")
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="t")
    slave.instantiate()
    yield slave, vr, md
    slave.freeInstance()
    shutil.rmtree(unzip, ignore_errors=True)


def _start(slave, vr, values, inputs):
    slave.reset()
    slave.setupExperiment(startTime=0.0)
    slave.setReal([vr[k] for k in values], list(values.values()))
    slave.enterInitializationMode()
    slave.setReal([vr[k] for k in inputs], list(inputs.values()))
    slave.exitInitializationMode()


def test_fmu_variables(fmu):
    _, vr, md = fmu
    for name in INPUT_NAMES + OUTPUT_NAMES + ("ice", "hold_rotor_speed", "rotor_speed_0"):
        assert name in vr
    ice = next(v for v in md.modelVariables if v.name == "ice")
    assert ice.variability == "tunable" and ice.causality == "parameter"


def _inputs_at(t):
    wind = 12.0 + 0.3 * t
    pitch = 0.02 if t < 4.0 else 0.06
    torque = 40_000.0 if t < 6.0 else 44_000.0
    return np.array([wind, pitch, torque])


def test_fmu_open_loop_matches_direct_integration(fmu, plant):
    slave, vr, _ = fmu
    h, n = 0.05, 200
    _start(slave, vr, {"pitch_0": 0.02, "gen_torque_0": 40_000.0, "rotor_speed_0": 1.2},
           dict(zip(INPUT_NAMES, _inputs_at(0.0))))
    names = ["rotor_speed", "gen_speed", "pitch", "tower_top_disp", "root_flap_moment_1",
             "thrust", "aero_torque"]
    refs = [vr[k] for k in names]
    fmu_out = []
    for k in range(n):
        slave.setReal([vr[k2] for k2 in INPUT_NAMES], list(_inputs_at(k * h)))
        slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        fmu_out.append(slave.getReal(refs))
    fmu_out = np.array(fmu_out)
    # direct integration (scipy RK45, tight tolerances) of the same rhs, inputs held per step
    q = np.array([0.0, 0.0, 0.2, 1.0, 1.225])
    x = plant.initial_state(_inputs_at(0.0), q, 1.2, 0.02, 40_000.0)
    f = plant.rhs.expand()
    direct = []
    for k in range(n):
        u = _inputs_at(k * h)
        sol = solve_ivp(lambda t, z: np.array(f(z, u, q)).ravel(), (0.0, h), x, rtol=1e-9,
                        atol=1e-9)
        x = sol.y[:, -1]
        y = dict(zip(OUTPUT_NAMES, np.array(plant.outputs(x, u, q)).ravel()))
        direct.append([y[k2] for k2 in names])
    direct = np.array(direct)
    scale = np.max(np.abs(direct), axis=0)
    err = np.max(np.abs(fmu_out - direct), axis=0) / scale
    # measured: 5e-6 (rotor speed) .. 7.5e-5 (aero torque) relative to the signal maximum
    assert np.all(err < 5e-4), dict(zip(names, err))
    # and the run did something: pitch moved to the new command, rotor speed changed
    assert fmu_out[-1, 2] == pytest.approx(0.06, abs=2e-3)
    assert abs(fmu_out[-1, 0] - fmu_out[0, 0]) > 0.01


def test_fmu_ice_hold_and_state(fmu):
    slave, vr, _ = fmu
    om0 = 1.1
    _start(slave, vr, {"hold_rotor_speed": 1.0, "rotor_speed_0": om0, "shear_exp": 0.0,
                       "tower_shadow": 0.0},
           {"wind_speed": 10.0, "pitch_command": 0.0, "gen_torque_command": 0.0})
    t, h = 0.0, 0.05
    for _ in range(40):
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    clean, om = slave.getReal([vr["aero_torque"], vr["rotor_speed"]])
    assert om == pytest.approx(om0, abs=1e-12)            # held despite zero generator torque
    state = slave.getFMUstate()
    slave.setReal([vr["ice"]], [1.0])                     # icing event between steps
    for _ in range(100):
        slave.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    iced = slave.getReal([vr["aero_torque"]])[0]
    assert iced < 0.8 * clean
    slave.setFMUstate(state)                              # restore: back to the clean state
    slave.setReal([vr["ice"]], [0.0])
    slave.doStep(currentCommunicationPoint=2.0, communicationStepSize=h)
    again = slave.getReal([vr["aero_torque"]])[0]
    assert again == pytest.approx(clean, rel=1e-3)
    slave.freeFMUstate(state)
