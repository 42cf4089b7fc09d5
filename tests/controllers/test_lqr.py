"""cosim.controllers.lqr: gains against scipy Riccati solutions on the linearisation printed in
REFERENCES.md section 4, closed-loop stability, and the component's behaviour."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve_continuous_are, solve_discrete_are
from scipy.signal import cont2discrete

from cosim.controllers.lqr import LQRController, linearization, lqr_gain
from cosim.models import reduced_model
from cosim.models.pendulum import STATE_NAMES, dynamics_function

# Scenario defaults for the pendulum (chosen here: peak force 29 N from theta1 = 0.1 rad)
Q = [10.0, 100.0, 100.0, 1.0, 1.0, 1.0]
R = [0.1]

# REFERENCES.md section 4: linearisation about upright (Bogdanov 2004 parameters), 4 digits
A_REF = np.zeros((6, 6))
A_REF[0:3, 3:6] = np.eye(3)
A_REF[3:6, 0:3] = [[0, -7.35, 0.7875], [0, 73.5, -33.075], [0, -58.8, 51.1]]
B_REF = np.array([[0, 0, 0, 0.6071, -1.5, 0.2857]]).T


@pytest.fixture(scope="module")
def model():
    return reduced_model("pendulum")


def test_linearization_matches_printed_and_finite_differences(model):
    A, B = linearization(model, np.zeros(6), np.zeros(1))
    np.testing.assert_allclose(A, A_REF, atol=1e-3)
    np.testing.assert_allclose(B, B_REF, atol=1e-4)
    # central finite differences of the dynamics at a non-trivial point
    f = dynamics_function()
    x0, u0, eps = np.array([0.1, 0.05, -0.04, 0.2, 0.3, -0.1]), np.array([2.0]), 1e-6
    A, B = linearization(model, x0, u0)
    A_fd = np.column_stack([(np.array(f(x0 + eps * e, u0)) - np.array(f(x0 - eps * e, u0))).ravel()
                            / (2 * eps) for e in np.eye(6)])
    B_fd = (np.array(f(x0, u0 + eps)) - np.array(f(x0, u0 - eps))) / (2 * eps)
    np.testing.assert_allclose(A, A_fd, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(B, B_fd, rtol=1e-6, atol=1e-7)


def test_continuous_gain_matches_care(model):
    K = lqr_gain(model, Q, R)
    assert K.shape == (1, 6)
    P = solve_continuous_are(A_REF, B_REF, np.diag(Q), np.diag(R))
    K_ref = np.linalg.solve(np.diag(R), B_REF.T @ P)
    np.testing.assert_allclose(K, K_ref, rtol=2e-3)  # printed matrices carry 4 digits
    assert np.all(np.linalg.eigvals(A_REF - B_REF @ K).real < 0)


def test_discrete_gain_matches_dare(model):
    dt = 0.01
    K = lqr_gain(model, Q, R, dt=dt)
    A, B = linearization(model, np.zeros(6), np.zeros(1))
    Ad, Bd, *_ = cont2discrete((A, B, np.eye(6), np.zeros((6, 1))), dt, method="zoh")
    P = solve_discrete_are(Ad, Bd, np.diag(Q), np.diag(R))
    K_ref = np.linalg.solve(np.diag(R) + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    np.testing.assert_allclose(K, K_ref, rtol=1e-8)
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1.0
    assert not np.allclose(K, lqr_gain(model, Q, R), rtol=1e-3)  # the discrete design differs


def test_gain_at_shifted_reference_is_translation_invariant(model):
    # the pendulum dynamics do not depend on the cart position x
    K0 = lqr_gain(model, Q, R)
    K1 = lqr_gain(model, Q, R, x_ref=[0.7, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(K1, K0, rtol=1e-10)


def test_bad_weights_rejected(model):
    with pytest.raises(ValueError, match="q needs 6"):
        lqr_gain(model, [1, 2, 3], R)
    with pytest.raises(ValueError, match="r > 0"):
        lqr_gain(model, Q, [0.0])


def make(**kw):
    c = LQRController("lqr", **{"q": Q, "r": R, **kw})
    c.setup(0.0)
    return c


def test_component_uses_model_parameters():
    c = make(model_parameters={"force_limit": 7.0})
    c.set_inputs({"theta1": 1.0})
    c.step(0.0, 0.01)
    assert c.outputs["force"] == 7.0


def test_component_variables_and_law():
    c = make(x_ref=[0.2, 0, 0, 0, 0, 0], u_ref=[1.0])
    assert list(c.inputs) == list(STATE_NAMES) and list(c.outputs) == ["force"]
    x = np.array([0.25, 0.01, -0.02, 0.0, 0.1, 0.0])
    c.set_inputs(dict(zip(STATE_NAMES, x)))
    c.init_outputs(0.0)
    expected = 1.0 - (c.K @ (x - [0.2, 0, 0, 0, 0, 0]))[0]
    assert c.outputs["force"] == pytest.approx(expected, rel=1e-12)
    assert abs(expected) < 50
    assert c.metrics()["K"] == pytest.approx(c.K.ravel().tolist())


def test_component_saturates_at_model_and_given_limits():
    c = make()
    c.set_inputs({"theta1": 1.0})  # K[theta1] < 0 -> u = -K x large positive
    c.step(0.0, 0.01)
    assert c.outputs["force"] == 50.0  # the model's u_ub
    c = make(u_min=[-5.0], u_max=[5.0])
    c.set_inputs({"theta1": -1.0})
    c.step(0.0, 0.01)
    assert c.outputs["force"] == -5.0


def test_component_discrete_designs_for_step_size(model):
    c = make(discrete=True)
    assert c.K is None
    c.step(0.0, 0.02)
    np.testing.assert_allclose(c.K, lqr_gain(model, Q, R, dt=0.02), rtol=1e-12)
    c.step(0.02, 0.05)  # a new step size -> redesign
    np.testing.assert_allclose(c.K, lqr_gain(model, Q, R, dt=0.05), rtol=1e-12)
    c = make(discrete=True, dt=0.01)
    np.testing.assert_allclose(c.K, lqr_gain(model, Q, R, dt=0.01), rtol=1e-12)


def test_component_errors():
    with pytest.raises(ValueError, match="unknown key 'components.lqr.parameters.gain'"):
        LQRController("lqr", q=Q, r=R, gain=3)
    with pytest.raises(ValueError, match="q and r are required"):
        LQRController("lqr")
    with pytest.raises(ValueError, match="x_ref: expected 6"):
        LQRController("lqr", q=Q, r=R, x_ref=[0, 0])
    with pytest.raises(ValueError, match="bad model_parameters"):
        LQRController("lqr", q=Q, r=R, model_parameters={"no_such": 1.0})
    with pytest.raises(ValueError, match="unknown reduced_model 'nope'; known: .*pendulum"):
        LQRController("lqr", q=Q, r=R, model="nope")


@pytest.mark.parametrize("discrete", [False, True])
def test_default_weights_stabilise_nonlinear_pendulum_from_0p1_rad(discrete):
    """Sampled (10 ms, zero-order hold) control of the nonlinear model: force within +-50 N
    without saturating, state back to < 1e-2 after 5 s."""
    c = make(discrete=discrete)
    f = dynamics_function()
    x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    peak, h = 0.0, 0.01
    for k in range(500):
        c.set_inputs(dict(zip(STATE_NAMES, x)))
        c.step(k * h, h)
        u = c.outputs["force"]
        peak = max(peak, abs(u))
        x = solve_ivp(lambda t, y: np.array(f(y, u)).ravel(), (0, h), x, rtol=1e-8,
                      atol=1e-10).y[:, -1]
    assert peak < 40.0
    assert np.max(np.abs(x)) < 1e-2
