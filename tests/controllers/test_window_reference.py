"""The neural window's reference LQR: the paper's continuous design where its sampled loop on the
grid is stable, else the discrete LQR of the zero-order-hold model (against python-control's
dlqr), so that a plant with fast LQR poles no longer makes the window diverge at t = 0."""
from __future__ import annotations

import casadi as ca
import control
import numpy as np
import pytest

from cosim.controllers.lqr import zoh_discretize
from cosim.controllers.window_reference import reference_lqr, sampled_spectral_radius
from cosim.models.reduced import ReducedModel


def double_integrator() -> ReducedModel:
    x, u, w = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("w", 0)
    f = ca.Function("f", [x, u, w], [ca.vertcat(x[1], u[0])])
    return ReducedModel("di", ("p", "v"), ("f",), f)


A = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])
H = 0.02


def test_slow_poles_keep_the_papers_continuous_design():
    Q, R = np.diag([1.0, 1.0]), np.eye(1)
    K, S, used = reference_lqr(double_integrator(), Q, R, np.zeros(2), np.zeros(1), None, H)
    Kc, Sc, _ = control.lqr(A, B, Q, R)
    assert used == "continuous"
    np.testing.assert_allclose(K, Kc, rtol=1e-9)
    np.testing.assert_allclose(S, Sc, rtol=1e-9)


def test_fast_poles_take_the_sampled_design_of_the_grid():
    Q, R = np.diag([4e8, 1.0]), np.eye(1)          # CARE poles about -100 +- 100j 1/s
    m = double_integrator()
    Kc, _, _ = control.lqr(A, B, Q, R)
    assert sampled_spectral_radius(m, Kc, np.zeros(2), np.zeros(1), None, H) > 1.0
    K, S, used = reference_lqr(m, Q, R, np.zeros(2), np.zeros(1), None, H)
    Ad, Bd = zoh_discretize(A, B, H)
    Kd, Sd, _ = control.dlqr(Ad, Bd, Q, R)
    assert used == "discrete"
    np.testing.assert_allclose(K, Kd, rtol=1e-8)
    np.testing.assert_allclose(S, Sd * H, rtol=1e-8)     # the window's cost sum_k h (...)
    assert np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))) < 1.0
    K2, _, used2 = reference_lqr(m, Q, R, np.zeros(2), np.zeros(1), None, H, "continuous")
    assert used2 == "continuous" and np.allclose(K2, Kc)
    with pytest.raises(ValueError, match="reference_design must be"):
        reference_lqr(m, Q, R, np.zeros(2), np.zeros(1), None, H, "sampled")


def test_the_neural_controller_on_fast_poles_runs_where_the_continuous_design_diverges(tmp_path):
    """Learning off (both rates 0): the command is the reference LQR, so with "auto" the run
    regulates, and with the paper's continuous design its window diverges at t = 0."""
    import cosim
    from tests.helpers import ROOT

    base = {"components.ctrl.parameters.learning_rate": 0.0,
            "components.ctrl.parameters.q": [4e6, 4e6, 4e6, 1.0, 1.0, 1.0],
            "simulation.stop_time": 0.5}
    ok = cosim.run(ROOT / "scenarios" / "pendulum_neural.toml", out=tmp_path / "auto",
                   plots=False, set=base)
    assert ok.ok, ok.error
    assert ok.metrics["ctrl"]["reference_design"] == "discrete"
    bad = cosim.run(ROOT / "scenarios" / "pendulum_neural.toml", out=tmp_path / "cont",
                    plots=False, set={**base, "components.ctrl.parameters.reference_design":
                                      "continuous",
                                      "components.ctrl.parameters.on_divergence": "error"})
    assert not bad.ok and "diverged" in bad.error


def test_a_stable_but_poor_sampled_loop_takes_the_discrete_design_too():
    """The bundled pendulum at 0.02 s stays continuous (the paper's figures); a grid so coarse
    that the continuous gain's sampled cost is far above the sampled optimum takes dlqr."""
    from cosim.controllers.window_reference import AUTO_TOLERANCE, sampled_cost_ratio
    from cosim.models import reduced_model

    m = reduced_model("pendulum")
    Q, R = np.diag([10.0, 100.0, 100.0, 1.0, 1.0, 1.0]), np.diag([0.1])
    x, u = np.zeros(6), np.zeros(1)
    Kc, _, _ = control.lqr(*_pendulum_ab(m), Q, R)
    fine = sampled_cost_ratio(m, Kc, Q, R, x, u, None, 0.02)
    coarse = sampled_cost_ratio(m, Kc, Q, R, x, u, None, 0.05)
    assert 1.0 <= fine <= AUTO_TOLERANCE < coarse
    assert reference_lqr(m, Q, R, x, u, None, 0.02)[2] == "continuous"
    K, _, used = reference_lqr(m, Q, R, x, u, None, 0.05)
    Ad, Bd = zoh_discretize(*_pendulum_ab(m), 0.05)
    assert used == "discrete" and np.allclose(K, control.dlqr(Ad, Bd, Q, R)[0], rtol=1e-8)


def _pendulum_ab(m):
    from cosim.controllers.lqr import linearization

    return linearization(m, np.zeros(6), np.zeros(1))
