"""Defect targets from measured states alone (controllers/mpc/state_targets.py) against analytic
one-step solutions of linear plants."""
import numpy as np
import pytest
from scipy.linalg import expm

from cosim.controllers.mpc.state_targets import StateDifferenceSamples


def _exact_step(A, B, c):
    """One ZOH step of xdot = A x + B u + c, exactly (augmented matrix exponential)."""
    n, m = A.shape[0], B.shape[1]

    def step(x0, u, w, h):
        M = np.zeros((n + m + 1, n + m + 1))
        M[:n, :n], M[:n, n:n + m], M[:n, -1] = A, B, c
        E = expm(M * h)
        return E[:n, :n] @ x0 + E[:n, n:n + m] @ u + E[:n, -1]
    return step


A_MODEL = np.array([[0.0, 1.0], [0.0, 0.0]])     # double integrator: q' = v, v' = u
B = np.array([[0.0], [1.0]])


def _samples(c_plant, A_plant, h, x0, u):
    model_step = _exact_step(A_MODEL, B, np.zeros(2))
    rates = lambda x, u_, w: A_MODEL @ x + B @ u_   # noqa: E731
    s = StateDifferenceSamples(model_step, rates)
    s.observe(x0)
    x1 = _exact_step(A_plant, B, c_plant)(x0, u, None, h)
    return s, s.sample(x1, u, np.zeros(0), h), x1


def test_a_constant_acceleration_defect_is_recovered_exactly():
    d, h = 0.7, 0.02
    s, (x_mid, xdot), x1 = _samples(np.array([0.0, d]), A_MODEL, h, np.array([0.3, -0.2]),
                                    np.array([1.5]))
    target = xdot - (A_MODEL @ x_mid + B @ np.array([1.5]))
    assert target[1] == pytest.approx(d, rel=1e-12)          # velocity row: h d / h
    assert target[0] == pytest.approx(d * h / 2, rel=1e-9)   # position row: (h^2 d / 2) / h
    assert np.allclose(x_mid, 0.5 * (np.array([0.3, -0.2]) + x1))


def test_a_missing_spring_is_recovered_at_the_mid_point_to_second_order():
    k, u = 4.0, np.array([0.2])
    A_plant = np.array([[0.0, 1.0], [-k, 0.0]])
    errs = []
    for h in (0.02, 0.01):
        _, (x_mid, xdot), _ = _samples(np.zeros(2), A_plant, h, np.array([0.5, 0.1]), u)
        target = xdot[1] - u[0]
        errs.append(abs(target - (-k * x_mid[0])) / (k * abs(x_mid[0])))
    assert errs[0] < 1e-3                     # 1e-4 relative at h = 0.02 s
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.1)   # second order in h


def test_no_sample_before_a_previous_state_and_the_state_is_carried_on():
    step = _exact_step(A_MODEL, B, np.zeros(2))
    s = StateDifferenceSamples(step, lambda x, u, w: A_MODEL @ x + B @ u)
    assert s.sample(np.ones(2), np.zeros(1), np.zeros(0), 0.01) is None   # first: remembered
    pair = s.sample(np.ones(2), np.zeros(1), np.zeros(0), 0.01)
    assert pair is not None and np.allclose(pair[0], 1.0)
