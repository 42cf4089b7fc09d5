"""Output-layer updates of the defect network (cosim.controllers.defect_update): RLS against the
closed-form ridge regression (numpy), NLMS's a-posteriori error, learning a real spring defect
faster than the paper's step, guards."""
import numpy as np
import pytest

from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.defect_update import (
    OutputLayerNLMS,
    OutputLayerRLS,
    features,
    output_layer,
    output_layer_update,
)
from cosim.models.pendulum import PendulumParams, dynamics_function, reduced_model

DEFECT = ("v", "omega1", "omega2")


def _net(**kw):
    return DefectNetwork.for_model(reduced_model(), defect_states=DEFECT, **kw)


def _spring_samples(net, n, seed=3, k=0.5):
    """(I, T) from the pendulum with joint springs k (N m/rad), the defect the model lacks."""
    rng = np.random.default_rng(seed)
    X = rng.normal(0, 1, (n, 6)) * np.array([0.2, 0.1, 0.1, 0.5, 1.0, 1.0])
    U = rng.normal(0, 5, (n, 1))
    Xd = np.array(dynamics_function(PendulumParams(k1=k, k2=k)).map(n)(X.T, U.T)).T
    return net.samples(X, Xd, U)


def test_rls_equals_ridge_regression():
    """With lam = 1, RLS from theta = 0, P = p0 I, fed sample by sample in two batches, ends at
    argmin sum |y - theta' phi|^2 + |theta|^2 / p0 (solved here by numpy)."""
    net = _net(hidden=6, seed=2)
    I, T = _spring_samples(net, 30)
    upd = OutputLayerRLS(net, forgetting=1.0, p0=10.0)
    upd.step((I[:11], T[:11]))
    upd.step((I[11:], T[11:]))
    Phi = features(net, I)
    Y = T / net.output_scale
    ridge = np.linalg.solve(Phi.T @ Phi + np.eye(Phi.shape[1]) / 10.0, Phi.T @ Y)
    assert np.allclose(output_layer(net), ridge, rtol=1e-6, atol=1e-8 * np.abs(ridge).max())
    # the network's own prediction uses the fitted layer
    assert np.allclose(net.predict(I), Phi @ ridge * net.output_scale, rtol=1e-9, atol=1e-12)


def test_nlms_never_increases_the_error_of_one_sample():
    net = _net(hidden=6, seed=2)
    I, T = _spring_samples(net, 20)
    upd = OutputLayerNLMS(net, eta=1.0)
    for k in range(len(I)):
        before = net.loss((I[k:k + 1], T[k:k + 1]))
        upd.step((I[k:k + 1], T[k:k + 1]))
        after = net.loss((I[k:k + 1], T[k:k + 1]))
        assert after <= before + 1e-15
        assert after == pytest.approx(0.0, abs=1e-20 + 1e-12 * before)  # eta = 1: exact fit


def test_rls_learns_the_spring_defect_much_faster_than_the_paper_step():
    """Same data, each sample once (40 samples), held-out error of the learned defect.  Nh = 16
    hidden neurons: more than the 10 inputs, so that the random features span the (nearly
    linear) spring defect."""
    test = _spring_samples(_net(), 200, seed=9)
    rls, paper = _net(seed=0, hidden=16), _net(seed=0, hidden=16)
    e_zero = rls.loss(test)
    upd = OutputLayerRLS(rls)
    train = _spring_samples(rls, 40, seed=4)
    for k in range(40):
        upd.step((train[0][k:k + 1], train[1][k:k + 1]))
        paper.train_step((train[0][k:k + 1], train[1][k:k + 1]))
    assert rls.loss(test) < 0.1 * e_zero           # learned most of the defect
    assert rls.loss(test) < 0.2 * paper.loss(test)


def test_rls_covariance_is_capped_with_forgetting_and_no_excitation():
    net = _net(hidden=4)
    I, T = _spring_samples(net, 1)
    upd = OutputLayerRLS(net, forgetting=0.9, p0=5.0)
    for _ in range(300):                 # the same sample again and again: no excitation
        upd.step((I, T))
    assert np.trace(upd.P) <= 5.0 * 5 * (1 + 1e-12)
    assert np.all(np.isfinite(net.params))


def test_guards():
    net = _net()
    for kw in ({"forgetting": 0.0}, {"forgetting": 1.5}, {"p0": 0.0}):
        with pytest.raises(ValueError, match="component 'c'"):
            output_layer_update(net, "rls", where="component 'c'", **kw)
    with pytest.raises(ValueError, match="in \\(0, 2\\)"):
        output_layer_update(net, "nlms", eta=2.0)
    with pytest.raises(ValueError, match="'paper', 'rls' or 'nlms'"):
        output_layer_update(net, "adam")
    assert output_layer_update(net, "paper") is None
    p = net.params.copy()
    assert np.isnan(OutputLayerRLS(net).step((np.full((1, net.n_inputs), np.nan),
                                              np.zeros((1, 3)))))
    assert np.array_equal(net.params, p)


def test_linear_term_network_is_the_reference_model_before_learning():
    """L and W start at zero: the network with a linear term predicts no defect, and its
    parameter layout keeps W first and b last (the gate scales both)."""
    net = _net(hidden=3, linear=True)
    I, _ = _spring_samples(net, 5)
    assert net.n_params == 3 * 3 + net.n_inputs * 3 + 3 + net.n_inputs * 3 + 3
    assert np.all(net.predict(I) == 0.0)


def test_rls_with_linear_term_equals_ridge_regression_on_both_layers():
    """RLS on theta = [W; L; b] with phi = [sigma(V' i_n + a); i_n; 1] ends at the ridge solution
    computed by numpy, and the network's prediction is Phi theta (the symbolic expression and
    the regressors agree)."""
    net = _net(hidden=4, seed=1, linear=True)
    I, T = _spring_samples(net, 25)
    upd = OutputLayerRLS(net, forgetting=1.0, p0=3.0)
    upd.step((I, T))
    Phi = features(net, I)
    assert Phi.shape == (25, 4 + net.n_inputs + 1)
    Y = T / net.output_scale
    ridge = np.linalg.solve(Phi.T @ Phi + np.eye(Phi.shape[1]) / 3.0, Phi.T @ Y)
    assert np.allclose(output_layer(net), ridge, rtol=1e-6, atol=1e-8 * np.abs(ridge).max())
    assert np.allclose(net.predict(I), Phi @ ridge * net.output_scale, rtol=1e-9, atol=1e-12)


def test_linear_term_learns_a_spring_defect_that_sigmoids_alone_do_not():
    """The joint-spring defect is linear in the angles (through the inverse mass matrix, nearly
    linear over these states): 30 samples fed once to RLS; held-out error with the linear term
    well below the same network without it (same seed, same Nh = 4, same prior)."""
    test = _spring_samples(_net(), 200, seed=9)
    with_l, without = _net(seed=0, hidden=4, linear=True), _net(seed=0, hidden=4)
    e_zero = with_l.loss(test)
    train = _spring_samples(with_l, 30, seed=4)
    for net in (with_l, without):
        OutputLayerRLS(net, p0=3.0).step(train)
    assert with_l.loss(test) < 0.05 * e_zero
    assert with_l.loss(test) < 0.3 * without.loss(test)


def test_anchored_network_learns_no_defect_at_the_operating_point():
    """anchored = True: after RLS on data with a constant offset in the defect, the network
    still predicts exactly zero at its input offset (the operating point), and the fit is the
    ridge regression on the regressors without the constant column."""
    net = _net(hidden=4, seed=1, linear=True, anchored=True)
    I, T = _spring_samples(net, 25)
    T = T + np.array([0.3, -0.2, 0.1])           # a bias: left to the disturbance observer
    OutputLayerRLS(net, p0=3.0).step((I, T))
    Phi = features(net, I)
    assert Phi.shape == (25, 4 + net.n_inputs)
    ridge = np.linalg.solve(Phi.T @ Phi + np.eye(Phi.shape[1]) / 3.0,
                            Phi.T @ (T / net.output_scale))
    assert np.allclose(output_layer(net), ridge, rtol=1e-6, atol=1e-8 * np.abs(ridge).max())
    assert np.abs(net.predict(I)).max() > 0.0
    assert np.all(net.predict(np.zeros(net.n_inputs)) == 0.0)
