"""``model = "fmu"`` from a wrapped MuJoCo FMU (``cosim.models.mujoco_linearization``), checked
against independent references: the textbook closed-form linearisation of a cart-pole, the
analytic double pendulum ``cosim.models.pendulum`` (Bogdanov 2004), python-control's LQR, and
closed loops of ``cosim.run`` on the wrapped plant.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from cosim.core.errors import InputError  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "models" / "data"
CARTPOLE_XML = DATA / "cartpole_mujoco.xml"
STATES = ["cart.q", "pole.q", "cart.qd", "pole.qd"]
# the cart-pole of models/data/cartpole_mujoco.xml: cart M, uniform rod m of length l, gravity g
M, MP, L, G = 1.0, 0.2, 0.6, 9.81


@pytest.fixture(scope="module")
def cartpole_fmu(tmp_path_factory):
    from cosim.fmus.mujoco_wrap import wrap_mujoco

    return wrap_mujoco(CARTPOLE_XML, tmp_path_factory.mktemp("out") / "CartPole.fmu")


def cartpole_textbook(M=M, m=MP, l=L, g=G):
    """A, B of the cart-pole linearised upright: (M + m) x'' + m lc th'' = u,
    m lc x'' + J th'' = m g lc th, with lc = l/2, J = m l^2/12 + m lc^2 (state x, th, x', th')."""
    lc = l / 2
    J = m * l ** 2 / 12 + m * lc ** 2
    det = (M + m) * J - (m * lc) ** 2
    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0
    A[2, 1] = -(m * lc) ** 2 * g / det
    A[3, 1] = (M + m) * m * g * lc / det
    B = np.array([[0.0], [0.0], [J / det], [-m * lc / det]])
    return A, B


def fmu_model(fmu, **kw):
    from cosim.models import reduced_model

    return reduced_model("fmu", fmu=str(fmu), **{"states": STATES, "inputs": ["push"], **kw})


def test_cartpole_matches_textbook_linearisation(cartpole_fmu):
    """A, B from MuJoCo equal the closed form to 1e-6 relative; bounds and units from the FMU."""
    m = fmu_model(cartpole_fmu)
    A, B = cartpole_textbook()
    lin = m.params
    assert np.abs(lin.A - A).max() <= 1e-6 * np.abs(A).max()
    assert np.abs(lin.B - B).max() <= 1e-6 * np.abs(B).max()
    np.testing.assert_allclose(lin.f0, 0.0, atol=1e-12)     # upright at rest: an equilibrium
    assert m.state_names == tuple(STATES) and m.control_names == ("push",)
    assert (m.u_lb[0], m.u_ub[0]) == (-20.0, 20.0)          # the actuator's ctrlrange
    assert m.units == {"cart.q": "m", "pole.q": "rad", "cart.qd": "m/s", "pole.qd": "rad/s",
                       "push": "N"}
    m2 = fmu_model(cartpole_fmu, u_min=[-5.0], u_max=[10.0])   # bounds for every controller
    assert (m2.u_lb[0], m2.u_ub[0]) == (-5.0, 10.0)
    # f is the linear model itself: a point off the operating point
    x, u = np.array([0.1, 0.05, -0.2, 0.3]), np.array([2.0])
    np.testing.assert_allclose(np.array(m.f(x, u, [])).ravel(), A @ x + B @ u, rtol=1e-6)


def test_parameters_change_the_model_only(cartpole_fmu):
    """parameters = {pole.mass, pole.damping, push.gear} give the closed form of that plant
    (inertia scaled with the mass, as the FMU's slave does); the state order is the listed one."""
    m = fmu_model(cartpole_fmu, parameters={"pole.mass": 0.3, "pole.damping": 0.05,
                                            "push.gear": 0.7},
                  states=["pole.q", "pole.qd", "cart.q", "cart.qd"])
    A, B = cartpole_textbook(m=0.3)
    # the damper adds -c th' to the pole equation: column th' of the inverse mass matrix times -c
    lc = L / 2
    J = 0.3 * L ** 2 / 12 + 0.3 * lc ** 2
    Minv = np.linalg.inv(np.array([[M + 0.3, 0.3 * lc], [0.3 * lc, J]]))
    A[2:, 3] = -0.05 * Minv[:, 1]
    order = [1, 3, 0, 2]
    np.testing.assert_allclose(m.params.A, A[np.ix_(order, order)], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(m.params.B, 0.7 * B[order], rtol=1e-6, atol=1e-9)  # gear 0.7


def test_double_pendulum_matches_analytic_model(tmp_path):
    """The bundled MuJoCo double pendulum (hinge2 relative) against cosim.models.pendulum
    (absolute angles) transformed to MuJoCo's coordinates, at an operating point off upright:
    1e-8 (measured A 1e-10, B 7e-10)."""
    from cosim.fmus.mujoco_pendulum import build
    from cosim.models import reduced_model
    from cosim.models.pendulum import linearize

    states = ["cart.q", "hinge1.q", "hinge2.q", "cart.qd", "hinge1.qd", "hinge2.qd"]
    about = {"hinge1.q": 0.1, "hinge2.q": -0.15, "hinge1.qd": 0.2}
    m = reduced_model("fmu", fmu=str(build()), states=states, inputs=["force"], about=about)
    # x_bogdanov = T x_mujoco: theta2 = hinge1 + hinge2
    T = np.eye(6)
    T[2, 1] = T[5, 4] = 1.0
    x_m = np.array([0.0, 0.1, -0.15, 0.0, 0.2, 0.0])
    A_b, B_b = linearize(x0=T @ x_m)
    Ti = np.linalg.inv(T)
    A_ref, B_ref = Ti @ A_b @ T, Ti @ B_b
    np.testing.assert_allclose(m.params.A, A_ref, rtol=1e-8, atol=1e-8 * np.abs(A_ref).max())
    np.testing.assert_allclose(m.params.B, B_ref, rtol=1e-8, atol=1e-8 * np.abs(B_ref).max())
    np.testing.assert_allclose(m.params.x0, x_m)


def test_lqr_on_fmu_model_equals_python_control(cartpole_fmu):
    """The project's LQR on model = "fmu" against control.lqr / control.dlqr on the closed form."""
    import control

    from cosim.controllers.lqr import LQRController, zoh_discretize

    A, B = cartpole_textbook()
    Q, R = np.diag([10.0, 50.0, 1.0, 1.0]), np.array([[0.1]])
    mp = {"fmu": str(cartpole_fmu), "states": STATES, "inputs": ["push"]}
    for discrete in (False, True):
        ctrl = LQRController("ctrl", model="fmu", model_parameters=mp, q=np.diag(Q).tolist(),
                             r=[0.1], discrete=discrete, dt=0.01 if discrete else None)
        ctrl.setup(0.0)
        if discrete:
            K_ref = control.dlqr(*zoh_discretize(A, B, 0.01), Q, R)[0]
        else:
            K_ref = control.lqr(A, B, Q, R)[0]
        assert np.abs(ctrl.K - K_ref).max() <= 0.03 * np.abs(K_ref).max()
        np.testing.assert_allclose(ctrl.K, K_ref, rtol=1e-9)   # in fact far closer than 3 %


def test_wrap_declares_ctrlrange_as_min_max(cartpole_fmu):
    """`cosim wrap mujoco` writes the actuator's ctrlrange as the input's min/max; the FMU still
    passes fmpy's schema and full validation."""
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(cartpole_fmu)) == []
    md = read_model_description(str(cartpole_fmu), validate=True)
    push = next(v for v in md.modelVariables if v.name == "push")
    assert (float(push.min), float(push.max), float(push.start)) == (-20.0, 20.0, 0.0)


def _scenario(fmu, controller, extra, stop=3.0):
    conns = [f"plant.{s} -> ctrl.{s}" for s in STATES] + ["ctrl.push -> plant.push"]
    return {
        "name": f"cartpole_{controller}", "connections": conns,
        "simulation": {"stop_time": stop, "step": 0.01, "algorithm": "gauss-seidel"},
        "components": {
            "plant": {"fmu": str(fmu), "parameters": {"pole.q_0": 0.2, "cart.q_0": 0.3}},
            "ctrl": {"controller": controller, "parameters": {
                "model": "fmu", "model_parameters": {"fmu": str(fmu), "states": STATES,
                                                     "inputs": ["push"]}, **extra}}},
        "metrics": {"final": {"kind": "final_norm", "states": [f"plant.{s}" for s in STATES]}},
        "output": {"plots": False},
    }


def test_lqr_on_fmu_model_stabilises_wrapped_cartpole(cartpole_fmu, tmp_path):
    """Closed loop: the pole starts 0.2 rad off upright, the cart 0.3 m off; after 5 s the
    state norm is below 1 % of the start (0.36; measured 0.0011)."""
    import cosim

    res = cosim.run(_scenario(cartpole_fmu, "lqr", {"q": [10.0, 50.0, 1.0, 1.0], "r": [0.1]},
                              stop=5.0), tmp_path / "lqr")
    assert res.error is None
    assert res.metrics["final"] < 0.01 * np.hypot(0.2, 0.3)


def test_nmpc_on_fmu_model_stabilises_wrapped_cartpole(cartpole_fmu, tmp_path):
    """The same with the NMPC on the linear FMU model: after 4 s the state norm is below 5 % of
    the start (measured 0.0061, 1.7 %), every solve succeeded."""
    import cosim

    extra = {"q": [10.0, 50.0, 1.0, 1.0], "r": [0.1], "prediction_window": 0.5,
             "steering_window": 0.02, "grid_step": 0.05, "terminal_weight": "lqr"}
    sc = _scenario(cartpole_fmu, "nmpc", extra, stop=4.0)
    sc["components"]["ctrl"]["step"] = 0.02
    res = cosim.run(sc, tmp_path / "nmpc")
    assert res.error is None
    assert res.metrics["ctrl"]["solver_failures"] == 0
    assert res.metrics["final"] < 0.05 * np.hypot(0.2, 0.3)


def test_neural_on_fmu_model(cartpole_fmu, tmp_path):
    """Neural control on the FMU's model: with learning off (learning_rate = 0) its control is
    the LQR's of the same model, so the cost equals the LQR run's; with learning on it
    stabilises the cart-pole too (measured: cost 4.2087 against the LQR's 4.1976, final norm
    0.0011).  No claim that learning helps here: the model is exact."""
    import cosim

    weights = {"q": [10.0, 50.0, 1.0, 1.0], "r": [0.1]}
    cost = {"kind": "quadratic_cost", "states": [f"plant.{s}" for s in STATES],
            "controls": ["ctrl.push"], **weights}
    runs = {}
    for tag, controller, extra in (("lqr", "lqr", {}),
                                   ("off", "neural", {"learning_rate": 0.0}),
                                   ("on", "neural", {"learning_rate": 1.0})):
        if controller == "neural":
            extra = {**extra, "prediction_window": 1.0, "grid_step": 0.02,
                     "terminal_weight": "lqr"}
        sc = _scenario(cartpole_fmu, controller, {**weights, **extra}, stop=5.0)
        sc["metrics"]["cost"] = cost
        runs[tag] = cosim.run(sc, tmp_path / tag).metrics
    assert runs["off"]["cost"] == pytest.approx(runs["lqr"]["cost"], rel=1e-9)
    assert runs["on"]["final"] < 0.01 * np.hypot(0.2, 0.3)
    assert runs["on"]["cost"] < 1.05 * runs["lqr"]["cost"]


def test_bad_state_and_input_names_are_one_line(cartpole_fmu):
    with pytest.raises(InputError, match=r"model_parameters.states .*'pole.v' is not one.*"
                       r"missing pole.qd") as e:
        fmu_model(cartpole_fmu, states=["cart.q", "pole.q", "cart.qd", "pole.v"])
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match=r"'pushh' is not a Real input of the FMU \(did you "
                       r"mean 'push'\?\) \(inputs: push\)"):
        fmu_model(cartpole_fmu, inputs=["pushh"])
    with pytest.raises(InputError, match=r"'pole.masss' is not a parameter"):
        fmu_model(cartpole_fmu, parameters={"pole.masss": 1.0})
    with pytest.raises(InputError, match=r"FMU file not found"):
        fmu_model(Path(cartpole_fmu).with_name("none.fmu"))
    with pytest.raises(InputError, match=r"unknown key 'input' of model 'fmu' \(keys: fmu, "):
        fmu_model(cartpole_fmu, input=["push"])
    with pytest.raises(InputError, match=r"about: 'pole.x' is neither a listed state"):
        fmu_model(cartpole_fmu, about={"pole.x": 0.1})


@pytest.mark.parametrize("controller", ["lqr", "nmpc", "neural"])
def test_bad_state_name_in_a_scenario_is_one_line(cartpole_fmu, tmp_path, controller):
    """Through cosim.run: the component, then the model's message, on one line (exit 2)."""
    import cosim

    sc = _scenario(cartpole_fmu, controller, {"q": [1.0] * 4, "r": [0.1]})
    sc["components"]["ctrl"]["parameters"]["model_parameters"]["states"][3] = "pole.v"
    with pytest.raises(InputError, match=r"ctrl.*model_parameters.states must list each of the "
                       r"FMU's joint positions and velocities once \('pole.v' is not one") as e:
        cosim.run(sc, tmp_path / controller)
    assert "\n" not in str(e.value) and e.value.exit_code == 2


SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "cartpole_mujoco_lqr.toml"


def test_shipped_scenario_wraps_the_mjcf_and_stabilises(tmp_path):
    """scenarios/cartpole_mujoco_lqr.toml names the MJCF file for the plant and for the model:
    both become the cached FMU on loading (so a sweep ships the FMU); its LQR gain is
    control.lqr's on the closed form and the run ends near upright (measured norm 0.0011)."""
    import control

    import cosim
    from cosim.scenario.scenario_file import load_scenario
    from cosim.sweep.shipping import PREFIX, pack

    sc = load_scenario(SCENARIO)
    plant = sc["components"]["plant"]["fmu"]
    mp = sc["components"]["ctrl"]["parameters"]["model_parameters"]
    assert plant.endswith(".fmu") and mp["fmu"] == plant
    job = pack(sc, {})
    assert job.scenario["components"]["ctrl"]["parameters"]["model_parameters"]["fmu"] \
        .startswith(PREFIX)
    res = cosim.run(SCENARIO, tmp_path / "run", plots=False)
    assert res.error is None
    A, B = cartpole_textbook()
    K_ref = control.lqr(A, B, np.diag([10.0, 50.0, 1.0, 1.0]), np.array([[0.1]]))[0]
    np.testing.assert_allclose(res.metrics["ctrl"]["K"], K_ref.ravel(), rtol=1e-5)
    assert res.metrics["final_state_norm"] < 0.01 * np.hypot(0.2, 0.3)
    assert res.metrics["max_force"] <= 20.0


def test_missing_mjcf_in_a_scenario_is_one_line(tmp_path):
    from cosim.scenario.scenario_file import ScenarioError, scenario_from_dict

    sc = {"simulation": {"stop_time": 1.0, "step": 0.01},
          "components": {"plant": {"fmu": "nowhere.xml"}}}
    with pytest.raises(ScenarioError, match=r"^components.plant.fmu: MuJoCo model file not found"):
        scenario_from_dict(sc, tmp_path)
