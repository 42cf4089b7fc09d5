"""Reduced turbine model: table interpolants, dynamics vs hand-written equations, bounds,
smoothness, and agreement with the plant's steady aerodynamics."""
import casadi as ca
import numpy as np
import pytest

import cosim.models
from cosim.models.turbine.bem import SteadyRotor
from cosim.models.turbine.params import DEG, RPM, nrel5mw
from cosim.models.turbine.reduced import default_table_file, read_table, reduced_model


@pytest.fixture(scope="module")
def rm():
    return reduced_model("nrel5mw")


def test_registry_and_bounds(rm):
    m = cosim.models.reduced_model("nrel5mw")
    assert m.state_names == ("rotor_speed", "tower_top_disp", "tower_top_vel", "pitch",
                             "pitch_rate", "gen_torque")
    assert m.control_names == ("pitch_command", "gen_torque_command")
    assert m.disturbance_names == ("wind_speed",)
    assert m.u_ub[1] == pytest.approx(47_402.91)          # Jonkman Table 7-2
    assert m.du_ub == pytest.approx([8 * DEG, 15_000.0])
    assert m.du_lb == pytest.approx([-8 * DEG, -15_000.0])
    assert m.u_lb[0] == 0.0 and m.u_ub[0] == pytest.approx(35 * DEG)
    assert np.all(m.x_scale > 0) and np.all(m.u_scale > 0)
    w = cosim.models.reduced_model("windpact15")
    assert w.params.turbine.tip_radius == 35.0


def test_interpolants_reproduce_table_nodes(rm):
    t = rm.params.table
    for i in (3, 11, 20):
        for j in (2, 5, 15, 30):
            th = t["pitch_deg"][j] * DEG
            assert float(rm.params.cp(th, t["tsr"][i])) == pytest.approx(t["cp"][i, j], abs=1e-9)
            assert float(rm.params.ct(th, t["tsr"][i])) == pytest.approx(t["ct"][i, j], abs=1e-9)


def test_dynamics_match_hand_written_equations(rm):
    p = nrel5mw()
    x = np.array([11.0 * RPM, 0.3, 0.05, 3 * DEG, 0.01, 40_000.0])
    u = np.array([4 * DEG, 42_000.0])
    w = 13.0
    xdot = np.array(rm.f(x, u, [w])).ravel()
    v = w - x[2]
    lam = x[0] * p.tip_radius / v
    cp = float(rm.params.cp(x[3], lam))
    ct = float(rm.params.ct(x[3], lam))
    rho, A = 1.225, np.pi * p.tip_radius ** 2
    m_a = 0.5 * rho * A * cp * v ** 3 / x[0]
    f_a = 0.5 * rho * A * ct * v ** 2
    J = 38_677_041.0 + 97.0 ** 2 * 534.116
    k_t = 1.81e6
    m_t = k_t / (2 * np.pi * 0.324) ** 2
    c_t = 2 * 0.01 * np.sqrt(k_t * m_t)
    expect = [(m_a - 97.0 * x[5]) / J, x[2], (f_a - c_t * x[2] - k_t * x[1]) / m_t, x[4],
              73.469 * (u[0] - x[3]) - 13.714 * x[4], (u[1] - x[5]) / 0.02]
    assert xdot == pytest.approx(expect, rel=1e-6)


def test_tower_frequency_of_reduced_model(rm):
    xs = ca.MX.sym("x", 6)
    J = np.array(ca.Function("J", [xs], [ca.jacobian(rm.f(xs, [0.0, 0.0], [0.0]), xs)])(
        [1.0, 0, 0, 0, 0, 0]))
    ev = np.linalg.eigvals(J[1:3, 1:3])
    assert np.abs(ev[0]) / (2 * np.pi) == pytest.approx(0.324, rel=1e-6)


def test_smooth_gradient_across_table_nodes(rm):
    """The B-spline has a continuous gradient: one-sided finite differences at a grid node agree."""
    cp = rm.params.cp
    t = rm.params.table
    lam0 = t["tsr"][12]
    eps = 1e-5
    left = (float(cp(0.0, lam0)) - float(cp(0.0, lam0 - eps))) / eps
    right = (float(cp(0.0, lam0 + eps)) - float(cp(0.0, lam0))) / eps
    assert left == pytest.approx(right, abs=1e-3)
    th, lam = ca.MX.sym("th"), ca.MX.sym("lam")
    grad = ca.Function("grad", [th, lam], [ca.gradient(cp(th, lam), ca.vertcat(th, lam))])
    gl = np.array(grad(0.0, lam0 - 1e-7)).ravel()
    gr = np.array(grad(0.0, lam0 + 1e-7)).ravel()
    assert gl == pytest.approx(gr, abs=1e-3)


def test_default_table_from_plant(rm):
    """The committed table was generated from the bundled plant FMU: its header says so, its
    values equal the plant's steady BEM, and the 5-MW peak Cp is near 0.482 at TSR ~7.5."""
    path = default_table_file("nrel5mw")
    t = read_table(path)
    assert any("aero_tables" in h for h in t["header"])  # written by cosim.aero_tables, now cosim.controllers.turbine.aero_tables
    assert any("FMU: turbine_nrel5mw" in h for h in t["header"])
    j0 = list(t["pitch_deg"]).index(0.0)
    k = int(np.argmax(t["cp"][:, j0]))
    assert t["cp"][k, j0] == pytest.approx(0.482, abs=0.01)
    assert 7.0 <= t["tsr"][k] <= 8.0
    rotor = SteadyRotor(nrel5mw())
    V = float(t["wind_speed"][0])
    for i, j in [(8, j0), (11, j0 + 4), (16, j0 + 10)]:
        r = rotor(V, t["tsr"][i] * V / 63.0, t["pitch_deg"][j] * DEG)
        assert t["cp"][i, j] == pytest.approx(r["cp"], abs=2e-4)
        assert t["ct"][i, j] == pytest.approx(r["ct"], abs=2e-4)
    # between nodes the spline stays close to the plant's own BEM
    r = rotor(V, 7.25 * V / 63.0, 2.5 * DEG)
    assert float(rm.params.cp(2.5 * DEG, 7.25)) == pytest.approx(r["cp"], abs=3e-3)


def test_bad_table_file(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        reduced_model("nrel5mw", tmp_path / "none.txt")
    bad = tmp_path / "bad.txt"
    bad.write_text("# Pitch angle vector\n0 1\n# TSR vector\n2 3\n# Power coefficient\n0.1 0.2\n0.3 0.4\n")
    with pytest.raises(ValueError, match="missing sections: ct"):
        reduced_model("nrel5mw", bad)


def test_reduced_model_tracks_plant_open_loop(rm):
    """Open-loop wind step 14 -> 16 m/s with fixed pitch/torque, uniform inflow: the reduced model
    (rigid drive train, table aerodynamics) follows the plant's rotor speed within ~0.5 %."""
    from cosim.models.turbine.operating import operating_point
    from cosim.models.turbine.plant import OUTPUT_NAMES, PlantModel

    plant = PlantModel(nrel5mw())
    op = operating_point("nrel5mw", 14.0)
    q = np.array([0.0, 0.0, 0.0, 0.0, 1.225])
    u0 = np.array([14.0, op["pitch"], op["gen_torque"]])
    x = plant.initial_state(u0, q, op["rotor_speed"], op["pitch"], op["gen_torque"])
    y0 = dict(zip(OUTPUT_NAMES, np.array(plant.outputs(x, u0, q)).ravel()))
    xr = np.array([op["rotor_speed"], y0["tower_top_disp"], 0.0, op["pitch"], 0.0, op["gen_torque"]])
    step, h = plant.stepper(2), 0.05
    f = lambda z, w: np.array(rm.f(z, u0[1:], [w])).ravel()
    worst = 0.0
    for k in range(300):
        w = 14.0 if k * h < 2.0 else 16.0
        x, y = step(x, np.array([w, u0[1], u0[2]]), q, h)
        k1 = f(xr, w)
        k2 = f(xr + h / 2 * k1, w)
        k3 = f(xr + h / 2 * k2, w)
        k4 = f(xr + h * k3, w)
        xr = xr + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        om_plant = float(y[OUTPUT_NAMES.index("rotor_speed")])
        worst = max(worst, abs(xr[0] / om_plant - 1))
    assert om_plant > 1.15 * op["rotor_speed"]        # the step really accelerated the rotor
    assert worst < 0.01
