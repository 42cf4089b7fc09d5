"""``model = "fmu"`` from Model Exchange FMUs (their derivatives) and Co-Simulation FMUs
(identification from saved states), and ``model = "file.py:function"``; each against an
independent reference: the analytic Jacobian of a damped pendulum (a C FMU, tests/helpers/fmu_sources/
pendulum_me.c), the analytic ``cosim.models.pendulum`` linearisation, python-control's LQR.
"""
from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

from cosim.core.errors import InputError
from tests.helpers.c_fmus import built, pendulum_me, vanderpol, vanderpol_cs_fmu  # noqa: F401

ML2 = 1.0 * 0.5 ** 2    # m l^2 of pendulum_me (m = 1 kg, l = 0.5 m)


@pytest.fixture(scope="module")
def me_fmus(tmp_path_factory):
    """(FMU with directional derivatives, the same FMU declaring none)."""
    return (built(tmp_path_factory, pendulum_me, directional=True),
            built(tmp_path_factory, pendulum_me, directional=False))


def me_reference(theta, omega, u, c=0.1, g=9.81, m=1.0, l=0.5):
    """Analytic A, B, f0 of pendulum_me in the state order (omega, theta)."""
    ml2 = m * l * l
    A = np.array([[-c / ml2, -m * g * l * np.cos(theta) / ml2], [1.0, 0.0]])
    B = np.array([[1.0 / ml2], [0.0]])
    f0 = np.array([(u - c * omega - m * g * l * np.sin(theta)) / ml2, omega])
    return A, B, f0


def _fmu_model(fmu, **kw):
    from cosim.models import reduced_model

    return reduced_model("fmu", fmu=str(fmu), **kw)


@pytest.mark.parametrize("directional", [True, False])
def test_model_exchange_jacobian_matches_analytic(me_fmus, directional):
    """Off equilibrium (theta 0.4 rad, omega 0.3 rad/s, u 0.5 N m), with a model-only damping:
    directional derivatives to 1e-12, central differences to 1e-7 relative."""
    fmu = me_fmus[0 if directional else 1]
    m = _fmu_model(fmu, states=["omega", "theta"], inputs=["u"], parameters={"c": 0.2},
                   about={"theta": 0.4, "omega": 0.3, "u": 0.5})
    A, B, f0 = me_reference(0.4, 0.3, 0.5, c=0.2)
    lin = m.params
    assert ("directional derivatives" in lin.method) == directional
    tol = 1e-12 if directional else 1e-7
    assert np.abs(lin.A - A).max() <= tol * np.abs(A).max()
    assert np.abs(lin.B - B).max() <= tol * np.abs(B).max()
    np.testing.assert_allclose(lin.f0, f0, rtol=1e-12)
    assert (m.u_lb[0], m.u_ub[0]) == (-2.0, 2.0)            # the input's declared min/max
    assert m.units == {"omega": "rad/s", "theta": "rad", "u": "N.m"}


def test_model_exchange_lqr_hanging_pendulum_equals_python_control(me_fmus):
    """Default operating point: the FMU's start state (hanging at rest), zero torque."""
    import control

    from cosim.controllers.lqr import lqr_gain

    m = _fmu_model(me_fmus[0], states=["theta", "omega"], inputs=["u"])
    A, B, _ = me_reference(0.0, 0.0, 0.0)
    A, B = A[::-1, ::-1], B[::-1]               # (theta, omega)
    K = lqr_gain(m, [10.0, 1.0], [0.1])
    K_ref = control.lqr(A, B, np.diag([10.0, 1.0]), np.array([[0.1]]))[0]
    np.testing.assert_allclose(K, K_ref, rtol=1e-9)


def test_model_exchange_states_must_be_continuous_states(me_fmus):
    with pytest.raises(InputError, match=r"continuous states once \('der\(theta\)' is not one "
                       r"\(did you mean 'theta'\?\); missing theta; valid: theta, omega\)") as e:
        _fmu_model(me_fmus[0], states=["der(theta)", "omega"], inputs=["u"])
    assert "\n" not in str(e.value)
    with pytest.raises(InputError, match=r"'m' is not a Real input of the FMU \(inputs: u\)"):
        _fmu_model(me_fmus[0], states=["theta", "omega"], inputs=["m"])


def test_fmi3_model_exchange_matches_analytic_van_der_pol(tmp_path_factory):
    """FMI 3.0 ME Van der Pol (no directional derivatives: central differences) off its limit
    cycle with a model-only mu: der(x0) = x1, der(x1) = mu (1 - x0^2) x1 - x0 + u."""
    fmu = built(tmp_path_factory, vanderpol)
    mu, x0, x1, u = 1.5, 0.5, -0.3, 0.2
    m = _fmu_model(fmu, states=["x1", "x0"], inputs=["u"], parameters={"mu": mu},
                   about={"x0": x0, "x1": x1, "u": u})
    A = np.array([[mu * (1 - x0 ** 2), -2 * mu * x0 * x1 - 1], [1.0, 0.0]])   # order x1, x0
    B = np.array([[1.0], [0.0]])
    f0 = np.array([mu * (1 - x0 ** 2) * x1 - x0 + u, x1])
    lin = m.params
    assert lin.method == "FMI 3.0 Model Exchange, central differences of the derivatives"
    np.testing.assert_allclose(lin.A, A, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(lin.B, B, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(lin.f0, f0, rtol=1e-12)
    # default operating point: the FMU's start state (2, 0)
    np.testing.assert_allclose(_fmu_model(fmu, states=["x0", "x1"], inputs=["u"]).params.x0,
                               [2.0, 0.0])


# ------------------------------------------------------------ Co-Simulation: identification
PENDULUM_STATES = ["x", "theta1", "theta2", "v", "omega1", "omega2"]


def test_cosimulation_identification_matches_analytic_pendulum(pendulum_fmu):
    """The bundled pendulum (pythonfmu CS FMU, RK4 inside) identified upright with a model-only
    heavier upper link: A within 1e-5 of max |A| (measured 2e-7), B within 1e-8."""
    from cosim.models.pendulum import PendulumParams, linearize

    m = _fmu_model(pendulum_fmu, states=PENDULUM_STATES, inputs=["force"],
                   parameters={"m2": 1.0})
    A, B = linearize(PendulumParams(m2=1.0))
    lin = m.params
    assert lin.method.startswith("Co-Simulation identification")
    assert np.abs(lin.A - A).max() <= 1e-5 * np.abs(A).max()
    assert np.abs(lin.B - B).max() <= 1e-8 * np.abs(B).max()
    assert np.abs(lin.f0).max() <= 1e-8
    assert lin.info["validation_error"] <= 1e-6
    # the default plant (m2 = 0.75 kg) is a different model: the parameter took effect
    A_nominal, _ = linearize()
    assert np.abs(A_nominal - A).max() > 1e3 * np.abs(lin.A - A).max()


def test_cosimulation_missing_state_is_one_line(pendulum_fmu):
    """Leaving a state out: the identified model cannot predict longer bursts (measured 7.3 %
    error without omega2, 3e-9 with every state)."""
    with pytest.raises(InputError, match=r"the listed states do not describe the FMU's motion"):
        _fmu_model(pendulum_fmu, states=PENDULUM_STATES[:5], inputs=["force"])
    with pytest.raises(InputError, match=r"'theta' is not a Real output of the FMU"):
        _fmu_model(pendulum_fmu, states=["theta", *PENDULUM_STATES[1:]], inputs=["force"])


def test_cosimulation_needs_an_equilibrium(pendulum_fmu):
    """1e-3 rad off upright (set through the FMU's start parameter theta1_0) the pendulum falls:
    refused, one line (measured free motion 0.0086 x the states' scales over a burst)."""
    with pytest.raises(InputError, match=r"^model_parameters.about: the operating point is not "
                       r"an equilibrium of the FMU \(.* 0.0086 x the states' scale in 10 steps\)"):
        _fmu_model(pendulum_fmu, states=PENDULUM_STATES, inputs=["force"],
                   about={"theta1": 1e-3})


def test_cosimulation_without_saved_states_is_one_line(vanderpol_cs_fmu):  # noqa: F811
    with pytest.raises(InputError, match=r"cannot save its state \(canGetAndSetFMUstate\)"):
        _fmu_model(vanderpol_cs_fmu, states=["x0", "x1"], inputs=["u0"])


# ------------------------------------------------------------------- file.py:function models
USER_MODEL = '''
import casadi as ca
from cosim.models.reduced import ReducedModel


def cartpole(M=1.0, m=0.2, l=0.6, g=9.81):
    """Cart-pole with a uniform rod (the nonlinear model, in CasADi)."""
    x, u, w = ca.SX.sym("x", 4), ca.SX.sym("u", 1), ca.SX.sym("w", 0)
    lc, J = l / 2, m * l ** 2 / 12 + m * (l / 2) ** 2
    th, thd = x[1], x[3]
    D = ca.vertcat(ca.horzcat(M + m, m * lc * ca.cos(th)), ca.horzcat(m * lc * ca.cos(th), J))
    rhs = ca.vertcat(u[0] + m * lc * ca.sin(th) * thd ** 2, m * g * lc * ca.sin(th))
    qdd = ca.solve(D, rhs)
    f = ca.Function("cartpole", [x, u, w], [ca.vertcat(x[2], x[3], qdd)])
    return ReducedModel("cartpole", ("cart.q", "pole.q", "cart.qd", "pole.qd"), ("push",), f,
                        u_lb=[-20.0], u_ub=[20.0])


def not_a_model():
    return 42
'''


@pytest.fixture()
def user_file(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "my_cartpole.py").write_text(textwrap.dedent(USER_MODEL))
    return tmp_path


def test_file_model_in_a_scenario_is_resolved_and_linearised(user_file):
    """``model = "models/my_cartpole.py:cartpole"`` relative to the scenario file; its LQR equals
    control.lqr on the textbook linearisation of the same cart-pole."""
    import control

    from cosim.scenario.build_system import build_system
    from cosim.scenario.scenario_file import load_scenario
    from tests.models.test_fmu_reduced_model import cartpole_textbook

    (user_file / "sc.toml").write_text(textwrap.dedent('''
        [simulation]
        stop_time = 0.1
        step = 0.01
        [components.ctrl]
        controller = "lqr"
        parameters = { model = "models/my_cartpole.py:cartpole", model_parameters = { m = 0.3 }, q = [1.0, 10.0, 1.0, 1.0], r = [0.1] }
        '''))
    sc = load_scenario(user_file / "sc.toml")
    assert sc["components"]["ctrl"]["parameters"]["model"] == \
        f"{user_file / 'models' / 'my_cartpole.py'}:cartpole"
    ctrl = build_system(sc).components["ctrl"]
    ctrl.setup(0.0)
    A, B = cartpole_textbook(m=0.3)
    K_ref = control.lqr(A, B, np.diag([1.0, 10.0, 1.0, 1.0]), np.array([[0.1]]))[0]
    np.testing.assert_allclose(ctrl.K, K_ref, rtol=1e-8)


@pytest.mark.parametrize("model, message", [
    ("missing.py:cartpole", r"missing.py:cartpole': file not found$"),
    ("models/my_cartpole.py:pendulum", r"my_cartpole.py defines no function 'pendulum'"),
    ("models/my_cartpole.py:not_a_model", r"not_a_model\(\) returned int, not a "
                                          r"cosim.models.reduced.ReducedModel"),
])
def test_file_model_errors_are_one_line(user_file, model, message):
    import cosim

    sc = {"simulation": {"stop_time": 0.1, "step": 0.01},
          "components": {"ctrl": {"controller": "lqr", "parameters": {
              "model": model, "q": [1.0] * 4, "r": [0.1]}}}}
    with pytest.raises(InputError, match=message) as e:
        cosim.run(sc, user_file / "out", base_dir=user_file)
    assert "\n" not in str(e.value)


def test_file_model_bad_parameters_are_one_line(user_file):
    from cosim.models import reduced_model

    with pytest.raises(InputError, match=r"cartpole\(\*\*model_parameters\) failed: .*'mass'"):
        reduced_model(f"{user_file / 'models' / 'my_cartpole.py'}:cartpole", mass=1.0)


def test_file_model_is_shipped_to_sweep_workers(user_file, tmp_path, monkeypatch):
    """cosim sweep --scheduler: the model file travels with the job and keeps its ':function'."""
    from cosim.scenario.scenario_file import scenario_from_dict
    from cosim.sweep.shipping import PREFIX, pack, unpack

    sc = scenario_from_dict({"simulation": {"stop_time": 0.1, "step": 0.01}, "components": {
        "ctrl": {"controller": "lqr", "parameters": {"model": "models/my_cartpole.py:cartpole",
                                                     "q": [1.0] * 4, "r": [0.1]}}}}, user_file)
    blobs: dict = {}
    job = pack(sc, blobs)
    shipped = job.scenario["components"]["ctrl"]["parameters"]["model"]
    assert shipped.startswith(PREFIX) and shipped.endswith("/my_cartpole.py:cartpole")
    monkeypatch.setenv("COSIM_WORKER_CACHE", str(tmp_path / "worker"))
    local = unpack(job, blobs, tmp_path / "run")
    file, function = local["components"]["ctrl"]["parameters"]["model"].rsplit(":", 1)
    assert function == "cartpole" and Path(file).read_text() == \
        (user_file / "models" / "my_cartpole.py").read_text()
