"""Adaptive defect network (cosim.controllers.defect_network): gradients, exactness at zero output
weights, learning of a known defect, guards."""
import casadi as ca
import numpy as np
import pytest

from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.mpc.transcription import TranscriptionProblem
from cosim.models.pendulum import PendulumParams, dynamics_function, reduced_model

DEFECT = ("v", "omega1", "omega2")


def _net(**kw):
    return DefectNetwork.for_model(reduced_model(), defect_states=DEFECT, **kw)


def _spring_data(n=40, seed=3, k=5.0):
    """Plant data of the pendulum with joint springs (the defect the reduced model lacks)."""
    rng = np.random.default_rng(seed)
    X = rng.normal(0, 1, (n, 6)) * np.array([0.2, 0.1, 0.1, 0.5, 1.0, 1.0])
    U = rng.normal(0, 5, (n, 1))
    Xd = np.array(dynamics_function(PendulumParams(k1=k, k2=k)).map(n)(X.T, U.T)).T
    return X, Xd, U


def test_gradient_matches_finite_differences():
    net = _net(hidden=5, seed=1, output_scale=[2.0] * 3)
    rng = np.random.default_rng(0)
    p = net.params + rng.normal(0, 0.3, net.n_params)   # non-zero W, b
    S = net.samples(*_spring_data(12))
    g = net.gradient(S, p)
    eps = 1e-6
    fd = np.array([(net.loss(S, p + eps * e) - net.loss(S, p - eps * e)) / (2 * eps)
                   for e in np.eye(net.n_params)])
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-7 * np.abs(fd).max())


def test_zero_output_weights_give_reference_model_exactly():
    m = reduced_model()
    net = _net(hidden=6, seed=4)
    # V is random (non-zero), W and b are zero
    W, V, a, _, b = net.unpack(ca.DM(net.params))
    assert float(ca.norm_fro(V)) > 0 and float(ca.norm_fro(W)) == 0 and float(ca.norm_2(b)) == 0
    f_aug = net.augment(m, DEFECT)
    rng = np.random.default_rng(2)
    for _ in range(20):
        x, u = rng.normal(0, 1, 6), rng.normal(0, 10, 1)
        assert np.array_equal(np.array(f_aug(x, u, [], net.params)), np.array(m.f(x, u, [])))
    # and the NMPC with the (untrained) network solves to the same trajectory as without it
    x0 = np.array([0.0, 0.05, -0.03, 0.0, 0.0, 0.0])
    Q, R = [10, 50, 50, 1, 1, 1], [0.1]
    s0 = TranscriptionProblem(m, 20, 0.05, Q=Q, R=R, solver="sqp").solve(x0)
    s1 = TranscriptionProblem(m, 20, 0.05, Q=Q, R=R, defect=net, solver="sqp").solve(
        x0, p_m=net.params)
    assert s0.success and s1.success
    assert np.allclose(s0.u, s1.u, atol=1e-9) and np.allclose(s0.x, s1.x, atol=1e-10)


def test_samples_targets_are_measured_minus_reference_rates():
    m = reduced_model()
    net = _net()
    X, Xd, U = _spring_data(7)
    I, T = net.samples(X, Xd, U)
    f0 = np.array(m.f.map(7)(X.T, U.T, np.zeros((0, 7)))).T
    assert np.allclose(T, Xd[:, 3:] - f0[:, 3:])
    # inputs: rates of the non-defect (kinematic) rows, then x, then u
    assert np.allclose(I, np.hstack([Xd[:, :3], X, U]))


def test_steepest_descent_learns_a_spring_defect():
    net = _net(hidden=8, learning_rate=0.2, output_scale=[5.0] * 3)
    X, Xd, U = _spring_data(40)
    S = net.samples(X, Xd, U)
    e0 = net.loss(S)
    for _ in range(200):
        net.train_step(S)
    assert net.loss(S) < 0.05 * e0
    # held-out data from the same plant: the network generalises
    St = net.samples(*_spring_data(40, seed=9))
    base = np.mean(St[1] ** 2)
    assert np.mean((net.predict(St[0]) - St[1]) ** 2) < 0.2 * base


def test_gradient_clipping_bounds_the_step():
    net = _net(learning_rate=1.0, clip=0.01)
    S = net.samples(*_spring_data(10, k=50.0))
    p0 = net.params.copy()
    net.train_step(S)
    assert np.linalg.norm(net.params - p0) <= 0.01 * (1 + 1e-9)


def test_defect_bound_limits_the_output():
    net = _net(defect_bound=0.5, hidden=4)
    p = net.params + 50.0                     # huge weights
    I = np.random.default_rng(0).normal(0, 3, (30, net.n_inputs))
    d = net.predict(I, p)
    assert np.all(np.abs(d) <= 0.5) and np.abs(d).max() > 0.4


def test_non_finite_data_is_rejected_without_changing_weights():
    net = _net()
    X, Xd, U = _spring_data(5)
    I, T = net.samples(X, Xd, U)
    T[0, 0] = np.nan
    p0 = net.params.copy()
    assert np.isnan(net.train_step((I, T)))
    assert np.array_equal(net.params, p0)


def test_unknown_defect_state_is_named():
    with pytest.raises(ValueError, match="'omega9' is not a state"):
        DefectNetwork.for_model(reduced_model(), defect_states=("omega9",))


def test_unbound_network_says_how_to_bind():
    net = DefectNetwork(4, 2)
    with pytest.raises(RuntimeError, match="augment"):
        net.samples(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)))
