"""Direct transcription by the implicit mid-point rule (cosim.controllers.mpc.transcription): against a
reference integrator on a linear system, the LQR limit, horizons, bounds, solver status."""
import casadi as ca
import control
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from cosim.controllers.mpc.transcription import Solution, TranscriptionProblem, midpoint_defect
from cosim.models.pendulum import linearize
from cosim.models.reduced import ReducedModel


def linear_model(A, B, **kw) -> ReducedModel:
    nx, nu = B.shape
    x, u, w = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("w", 0)
    f = ca.Function("lin", [x, u, w], [ca.DM(A) @ x + ca.DM(B) @ u])
    return ReducedModel("linear", tuple(f"x{i}" for i in range(nx)),
                        tuple(f"u{i}" for i in range(nu)), f, **kw)


# damped two-mass oscillator with one force input
A_OSC = np.array([[0, 0, 1, 0], [0, 0, 0, 1], [-2, 1, -0.1, 0], [1, -1, 0, -0.2]], float)
B_OSC = np.array([[0], [0], [1], [0]], float)


def _replay(A, B, x0, U, dt):
    """Exact (matrix exponential) and scipy solve_ivp responses to piecewise-constant U."""
    nx = A.shape[0]
    M = expm(np.block([[A, B], [np.zeros((B.shape[1], nx + B.shape[1]))]]) * dt)
    Ad, Bd = M[:nx, :nx], M[:nx, nx:]
    xe, xi = [np.array(x0, float)], [np.array(x0, float)]
    for k, u in enumerate(U):
        xe.append(Ad @ xe[-1] + Bd @ u)
        r = solve_ivp(lambda t, x: A @ x + B @ u, (0, dt), xi[-1], rtol=1e-11, atol=1e-12)
        xi.append(r.y[:, -1])
    return np.array(xe), np.array(xi)


def test_midpoint_defect_is_the_implicit_midpoint_rule():
    f = lambda x, u, w: ca.DM(A_OSC) @ x + ca.DM(B_OSC) @ u
    xk, uk, dt = np.array([0.3, -0.2, 0.1, 0.5]), np.array([0.7]), 0.05
    # closed form of the mid-point (Cayley) step for a linear system
    I = np.eye(4)
    xk1 = np.linalg.solve(I - dt / 2 * A_OSC, (I + dt / 2 * A_OSC) @ xk + dt * B_OSC @ uk)
    assert np.allclose(np.array(midpoint_defect(f, xk, xk1, uk, [], dt)).ravel(), 0, atol=1e-14)
    assert np.abs(np.array(midpoint_defect(f, xk, xk, uk, [], dt))).max() > 1e-3


@pytest.mark.parametrize("solver", ["ipopt", "sqp"])
def test_transcription_matches_reference_integrator_second_order(solver):
    m = linear_model(A_OSC, B_OSC, u_lb=[-0.5], u_ub=[0.5])
    x0 = np.array([1.0, -0.5, 0.0, 0.3])
    errs = []
    for dt in (0.04, 0.02):
        N = int(round(2.0 / dt))
        sol = TranscriptionProblem(m, N, dt, Q=[1, 1, 0.1, 0.1], R=[0.01], solver=solver).solve(x0)
        assert sol.success, sol.status
        assert np.all(np.abs(sol.u) <= 0.5 + 1e-7) and np.isclose(np.abs(sol.u).max(), 0.5)
        xe, xi = _replay(A_OSC, B_OSC, x0, sol.u, dt)
        assert np.allclose(xe, xi, atol=1e-8)           # the two references agree
        errs.append(np.abs(sol.x - xe).max())
    assert errs[0] < 5e-3
    assert 3.0 < errs[0] / errs[1] < 5.0                # second order: halving dt -> /4


def test_long_window_reproduces_lqr():
    """A long window on the linear pendulum gives the continuous LQR law of control.lqr."""
    A, B = linearize()
    Q, R = np.diag([10, 50, 50, 1, 1, 1]), np.diag([0.1])
    K, S, _ = control.lqr(A, B, Q, R)
    m = linear_model(A, B)
    x0 = np.array([0.05, 0.02, -0.01, 0.0, 0.1, 0.0])
    dt, N = 0.01, 600                                    # 6 s window, no terminal weight
    sol = TranscriptionProblem(m, N, dt, Q=Q, R=R, solver="sqp").solve(x0)
    assert sol.success, sol.status
    # the mid-point control u_k acts at the interval's mid-point: u_k = -K (x_k + x_{k+1}) / 2
    xm = 0.5 * (sol.x[:-1] + sol.x[1:])
    u_mid = -(xm @ K.T)
    span = slice(0, 100)                                 # first second of the window
    assert np.abs(sol.u[span] - u_mid[span]).max() < 1e-4 * np.abs(u_mid[span]).max()
    # so u_0 -> -K x0 at first order in dt (u_0 = -K x(dt/2)); check with the CARE solution
    # as terminal weight (a short window then gives the same law)
    gaps = []
    for h in (0.01, 0.005):
        sp = TranscriptionProblem(m, int(round(0.5 / h)), h, Q=Q, R=R, P=S, solver="ipopt").solve(x0)
        assert sp.success
        gaps.append(abs(sp.u[0, 0] + K[0] @ x0))
        if h == 0.01:
            assert np.allclose(sp.u[:50], sol.u[:50], rtol=1e-4, atol=1e-4)
    assert gaps[0] < 0.1 * abs(K[0] @ x0)
    assert 1.7 < gaps[0] / gaps[1] < 2.3


def test_control_horizon_rates_and_state_bounds():
    m = linear_model(A_OSC, B_OSC, du_lb=[-5.0], du_ub=[5.0], x_lb=[-np.inf, -np.inf, -0.8, -np.inf])
    prob = TranscriptionProblem(m, 40, 0.05, control_steps=10, Q=[1, 1, 0.1, 0.1], R=[0.01])
    sol = prob.solve(np.array([1.0, -0.5, 0.0, 0.3]), u_prev=[0.0])
    assert sol.success, sol.status
    assert np.allclose(sol.u[10:], sol.u[9])                          # du/dt = 0 after Tc
    rates = np.diff(np.concatenate([[0.0], sol.u[:, 0]])) / 0.05
    assert np.all(np.abs(rates) <= 5.0 + 1e-6) and np.abs(rates).max() > 4.9
    assert sol.x[1:, 2].min() >= -0.8 - 1e-6   # active: unconstrained minimum is about -1.16


def test_reference_trajectory_and_cost():
    m = linear_model(A_OSC, B_OSC)
    N, dt = 30, 0.05
    t = np.arange(N + 1) * dt
    x_ref = np.zeros((N + 1, 4)); x_ref[:, 0] = 0.2 * np.sin(2 * t)
    u_ref = np.full((N, 1), 0.1)
    Q, R = np.diag([5, 1, 0.1, 0.1]), np.diag([0.01])
    prob = TranscriptionProblem(m, N, dt, Q=Q, R=R)
    sol = prob.solve(np.zeros(4), x_ref=x_ref, u_ref=u_ref, u_prev=[0.0])
    xm, rm = 0.5 * (sol.x[:-1] + sol.x[1:]), 0.5 * (x_ref[:-1] + x_ref[1:])
    J = dt * (np.einsum("ki,ij,kj", xm - rm, Q, xm - rm)
              + np.einsum("ki,ij,kj", sol.u - u_ref, R, sol.u - u_ref))
    assert np.isclose(sol.cost, J, rtol=1e-9)
    # it tracks: the cost is well below that of doing nothing
    J0 = dt * np.einsum("ki,ij,kj", rm, Q, rm) + dt * np.sum(R[0, 0] * 0.1 ** 2) * N
    assert sol.cost < 0.5 * J0
    with pytest.raises(ValueError, match=r"x_ref: expected shape \(31, 4\)"):
        prob.solve(np.zeros(4), x_ref=x_ref[:-1])


def test_warm_start_shift_and_failure_reporting():
    m = linear_model(A_OSC, B_OSC)
    from cosim.models.pendulum import reduced_model
    prob = TranscriptionProblem(reduced_model(), 20, 0.05, solver="ipopt", max_iter=1)
    sol = prob.solve(np.array([0.0, 0.2, -0.1, 0, 0, 0]))
    assert sol.success is False and sol.iterations <= 1 and "Maximum" in sol.status
    sh = Solution(np.arange(6.0)[:, None] * np.ones((1, 2)), np.arange(5.0)[:, None], "", True, 0, 0)
    s2 = sh.shifted(2)
    assert np.array_equal(s2.x[:, 0], [2, 3, 4, 5, 5, 5]) and np.array_equal(s2.u[:, 0], [2, 3, 4, 4, 4])
    budget = TranscriptionProblem(m, 20, 0.05, solver="sqp", time_budget_s=1e-9).solve(np.ones(4))
    assert not budget.success and "time budget" in budget.status
    with pytest.raises(ValueError, match="fatrop"):
        TranscriptionProblem(m, 20, 0.05, solver="fatrop")


def test_measured_disturbance_enters_the_model():
    """A model with a disturbance input w (as the wind turbine's wind speed): a constant force
    w on mass 1 is rejected exactly as a linear model with that input predicts."""
    nx = 4
    x, u, w = ca.SX.sym("x", nx), ca.SX.sym("u", 1), ca.SX.sym("w", 1)
    E = np.array([[0], [0], [1.0], [0]])
    f = ca.Function("lin_w", [x, u, w], [ca.DM(A_OSC) @ x + ca.DM(B_OSC) @ u + ca.DM(E) @ w])
    m = ReducedModel("lin_w", ("a", "b", "va", "vb"), ("f",), f, disturbance_names=("gust",))
    prob = TranscriptionProblem(m, 40, 0.05, Q=[1, 1, 0.1, 0.1], R=[1e-4])
    sol = prob.solve(np.zeros(4), w=[0.7], u_prev=[0.0])
    assert sol.success
    # with an almost free control the input cancels the disturbance on the same row
    assert np.allclose(sol.u[5:-5, 0], -0.7, atol=2e-2)
    with pytest.raises(ValueError, match="w: expected 1 values"):
        prob.solve(np.zeros(4))
