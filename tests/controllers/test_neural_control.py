"""Neural control (Bottasso et al. 2006, Eqs. 9-16): co-state gradient vs finite differences, the
reference-control property, and the pendulum experiments of Figs. 6-7 against an independent
plant (CVODES integration of cosim.models.pendulum, with joint springs for the mismatch case)."""
from __future__ import annotations

import tomllib
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from cosim.controllers.lqr import lqr_design, lqr_gain
from cosim.controllers.neural_control import NeuralController, settle_time
from cosim.controllers.shape_functions import shape_matrix
from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
Q = [10.0, 100.0, 100.0, 1.0, 1.0, 1.0]
R = [0.1]


def scenario_parts(name):
    sc = tomllib.loads((SCENARIOS / name).read_text())
    return (sc["components"]["plant"]["parameters"], dict(sc["components"]["ctrl"]["parameters"]),
            sc["metrics"]["regulation_cost"])


def closed_loop(ctrl, plant_params: dict, stop_time: float, h: float = 0.01, lqr_K=None,
                norm: str = "transversality_norm"):
    """Run ``ctrl`` (or u = clip(-K x) if lqr_K is given) on a CVODES-integrated pendulum.

    Ordering as cosim's gauss-seidel master with a plant without feedthrough: at each t the
    controller reads the plant at t and its command is held over [t, t + h).  Returns
    (times, states (n, 6), forces (n,), transversality norms (n,))."""
    pp = {k: v for k, v in plant_params.items() if not k.endswith("_0")}
    x0 = np.array([plant_params.get(f"{s}_0", 0.0) for s in STATE_NAMES])
    p = PendulumParams(**pp)
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u")
    F = ca.integrator("plant", "cvodes", {"x": x, "p": u, "ode": dynamics(x, u, p)}, 0, h,
                      {"abstol": 1e-10, "reltol": 1e-10})
    f = ca.Function("f", [x, u], [dynamics(x, u, p)])
    xs, force = x0.copy(), 0.0
    xdot = np.array(f(xs, force)).ravel()

    def feed():
        ctrl.set_inputs({s: float(v) for s, v in zip(STATE_NAMES, xs)})
        ctrl.set_inputs({f"der_{s}": float(v) for s, v in zip(STATE_NAMES, xdot)
                         if f"der_{s}" in ctrl.inputs})

    if lqr_K is None:
        ctrl.setup(0.0)
        feed()
        ctrl.init_outputs(0.0)
    T, X, U, N = [], [], [], []
    for k in range(int(round(stop_time / h)) + 1):
        t = k * h
        if lqr_K is None:
            feed()
            ctrl.step(t, h)
            force = ctrl.outputs["force"]
            N.append(ctrl.outputs[norm])
        else:
            force = float(np.clip(-(lqr_K @ xs)[0], -50, 50))
        T.append(t)
        X.append(xs.copy())
        U.append(force)
        xs = np.array(F(x0=xs, p=force)["xf"]).ravel()
        xdot = np.array(f(xs, force)).ravel()
    return np.array(T), np.array(X), np.array(U), np.array(N)


def regulation_cost(T, X, U, q, r):
    """Integral of x'Qx (trapezoid) + u'Ru (left rectangles), as cosim.run.metrics does."""
    xq = np.einsum("ij,j,ij->i", X, np.asarray(q), X)
    dt = np.diff(T)
    return float(np.sum(dt * 0.5 * (xq[1:] + xq[:-1])) + np.sum(dt * r[0] * U[:-1] ** 2))


# --- shape functions ----------------------------------------------------------------------------
def test_hat_functions_interpolate_nodes_and_sum_to_one():
    t = np.linspace(0.0, 1.5, 31)
    phi = shape_matrix("hat", 6, t, 1.5)
    assert np.allclose(phi.sum(axis=1), 1.0)
    nodes = np.linspace(0, 1.5, 6)
    assert np.allclose(shape_matrix("hat", 6, nodes, 1.5), np.eye(6))
    # linear between nodes: halfway between node 1 and 2 both weigh 0.5
    assert np.allclose(shape_matrix("hat", 6, [0.45], 1.5)[0, 1:3], [0.5, 0.5])


def test_constant_shape_functions_and_errors():
    phi = shape_matrix("constant", 3, [0.0, 0.49, 0.51, 1.49, 1.5], 1.5)
    assert np.array_equal(phi.argmax(axis=1), [0, 0, 1, 2, 2])
    assert np.allclose(phi.sum(axis=1), 1.0)
    with pytest.raises(ValueError, match="unknown shape-function kind 'cubic'"):
        shape_matrix("cubic", 3, [0.0], 1.0)
    with pytest.raises(ValueError, match="n_nodes >= 2"):
        shape_matrix("hat", 1, [0.0], 1.0)


# --- Eqs. 12-15: the co-state sweep gives the gradient of the window cost -------------------------
@pytest.mark.parametrize("adaptive,terminal", [(False, None), (True, None), (False, "lqr")])
def test_costate_gradient_matches_finite_differences(adaptive, terminal):
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.6, grid_step=0.02, n_nodes=4,
                         adaptive=adaptive, network_bias=True, v_max=[5.0], jit=False,
                         terminal_weight=terminal)
    c.setup(0.0)
    rng = np.random.default_rng(3)
    pc = c.p_c + 0.1 * rng.normal(size=c.p_c.size)  # non-zero output weights
    pm = c.p_m + 0.1 * rng.normal(size=c.p_m.size)  # a non-trivial defect network
    x0 = np.array([0.05, 0.08, -0.04, 0.2, -0.3, 0.4])
    w = np.zeros(0)
    J, J_pc, X, U, Lam = (np.array(a) for a in c.window.sweep(x0, w, pc, pm))
    J_pc = J_pc.ravel()
    if terminal is None:
        assert np.allclose(Lam[:, -1], 0.0)  # Eq. 13b: lambda(t + Tp) = 0
    else:  # lambda_N = 2 S (x_N - x*) with S the CARE solution
        S = lqr_design(c.model, Q, R)[1]
        assert np.allclose(Lam[:, -1], 2 * S @ X[:, -1], rtol=1e-10, atol=1e-12)
    assert np.allclose(X[:, 0], x0)      # Eq. 12b
    fd = np.empty_like(J_pc)
    eps = 1e-6
    for i in range(pc.size):
        d = np.zeros_like(pc)
        d[i] = eps
        fd[i] = (float(c.window.cost(x0, w, pc + d, pm))
                 - float(c.window.cost(x0, w, pc - d, pm))) / (2 * eps)
    assert np.max(np.abs(fd)) > 1e-3  # the test is not comparing zeros
    assert np.max(np.abs(J_pc - fd)) <= 1e-6 * np.max(np.abs(fd)) + 1e-9
    assert J.item() == pytest.approx(float(c.window.cost(x0, w, pc, pm)), rel=1e-12)


def test_steepest_descent_step_lowers_window_cost():
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=1.0, learning_rate=0.05,
                         variant="paper", jit=False)   # Eq. 14: one fixed-eta step
    c.setup(0.0)
    x0 = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    w = np.zeros(0)
    J0 = float(c.window.cost(x0, w, c.p_c, c.p_m))
    _, pc_new, norm, J, norm_new, *_ = c.window.update(x0, w, c.p_c, c.p_m, 0.05)
    g = np.array(c.window.sweep(x0, w, c.p_c, c.p_m)[1]).ravel()
    assert float(norm) == pytest.approx(np.linalg.norm(g), rel=1e-12)
    assert np.allclose(np.array(pc_new).ravel(), c.p_c - 0.05 * g)  # Eq. 14
    assert float(J) == pytest.approx(J0, rel=1e-12)
    assert float(c.window.cost(x0, w, pc_new, c.p_m)) < J0
    g_new = np.array(c.window.sweep(x0, w, np.array(pc_new).ravel(), c.p_m)[1]).ravel()
    assert float(norm_new) == pytest.approx(np.linalg.norm(g_new), rel=1e-12)


def test_cauchy_step_is_the_exact_line_minimiser_of_the_window_cost():
    """step_rule = "cauchy": the step along -J_pc has length g'g / g'Hg; checked against a
    finite-difference second derivative of the window cost along g, and the cost on that line
    is (to the quadratic model's accuracy) least at the step taken."""
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=1.0, learning_rate=1.0,
                         step_rule="cauchy", max_step=None, jit=False, terminal_weight="lqr",
                         iterations_per_step=1)
    c.setup(0.0)
    x0 = np.array([0.0, 0.1, -0.05, 0.0, 0.2, 0.0])
    w = np.zeros(0)
    pc = c.p_c.copy()
    g = np.array(c.window.sweep(x0, w, pc, c.p_m)[1]).ravel()
    cost = lambda a: float(c.window.cost(x0, w, pc - a * g, c.p_m))
    eps = 1e-3
    curv = (cost(eps) - 2 * cost(0.0) + cost(-eps)) / eps ** 2   # g'Hg
    alpha = g @ g / curv
    pc_new = c.window.update(x0, w, pc, c.p_m, 1.0)[1]
    step = pc - np.array(pc_new).ravel()
    assert np.allclose(step, alpha * g, rtol=1e-4)
    assert cost(alpha) < min(cost(0.8 * alpha), cost(1.2 * alpha))


# --- the network training on a replay of recent states (affine projection) -----------------------
def _replay_controller(**kw):
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.6, grid_step=0.02, n_nodes=4,
                         terminal_weight="lqr", replay_states=2, v_max_scale=0.0, jit=False, **kw)
    c.setup(0.0)
    return c


def test_replay_terms_match_finite_differences():
    """projection_terms: column j of E_U is the co-state J_U at state j (as ``terms``), and the
    rows of G are dU/dp_c there, against central differences of the network's nodal values;
    nodal_hessian against central differences of J_U in the nodal values."""
    c = _replay_controller()
    rng = np.random.default_rng(5)
    pc = c.p_c + 0.1 * rng.normal(size=c.p_c.size)
    X = np.array([[0.05, 0.08, -0.04, 0.2, -0.3, 0.4], [0.0, 0.1, 0.0, 0.0, 0.0, 0.0],
                  [-0.1, 0.02, 0.05, 0.0, 0.3, -0.2]]).T
    w = np.zeros(0)
    E, G = (np.array(a) for a in c.window.projection_terms(X, np.zeros((0, 3)), pc, c.p_m))
    n = E.shape[0]
    eps = 1e-6
    for j in range(3):
        J_U = np.array(c.window.terms(X[:, j], w, pc, c.p_m)[2]).ravel(order="F")
        assert np.allclose(E[:, j], J_U, rtol=1e-12, atol=1e-15)
        fd = np.empty((n, pc.size))
        for i in range(pc.size):
            d = np.zeros_like(pc)
            d[i] = eps
            up, dn = (np.array(c.window.nodal(X[:, j], w, pc + s * d)).ravel(order="F")
                      for s in (1, -1))
            fd[:, i] = (up - dn) / (2 * eps)
        assert np.max(np.abs(fd)) > 1e-2      # not comparing zeros
        assert np.allclose(G[j * n:(j + 1) * n], fd, rtol=1e-6, atol=1e-8)
    # the Hessian of the window cost in the nodal values, through a direct-nodal network
    x0 = X[:, 0]
    H = np.array(c.window.nodal_hessian(x0, w, pc, c.p_m))
    U0 = np.array(c.window.nodal(x0, w, pc))
    Hfd = np.empty((n, n))
    for i in range(n):
        d = np.zeros(n)
        d[i] = 1e-5
        up, dn = (np.array(c.window.nodal_sweep_at(x0, w, U0 + s * d.reshape(U0.shape, order="F"),
                                                  c.p_m)).ravel(order="F") for s in (1, -1))
        Hfd[:, i] = (up - dn) / 2e-5
    assert np.allclose(H, Hfd, rtol=1e-5, atol=1e-8 * np.abs(H).max())
    assert np.allclose(H, H.T, rtol=1e-8, atol=1e-12 * np.abs(H).max())


def test_affine_projection_step_makes_every_replayed_state_nearly_optimal():
    """Affine-projection steps with the replay full: the window violation J_U at the current and
    both replayed states falls at once, though the three states differ by a few per cent only:
    by more than 5x after one step (Gauss-Newton with the Hessian at rest, on a window cost not
    exactly quadratic in the nodal values), by more than 50x after three."""
    w = np.zeros(0)
    base = np.array([0.02, 0.1, -0.05, 0.1, 0.2, -0.1])
    states = [base * (1 + 0.02 * k) + 0.002 * k * np.array([0, 0, 0, 1, -1, 1]) for k in range(3)]
    for iterations, floor in ((1, 0.2), (3, 0.02)):
        c = _replay_controller(replay_iterations=iterations)
        for x in states[:2]:
            c._remember(x, w)
        pc = c.p_c.copy()
        before = [np.linalg.norm(np.array(c.window.terms(x, w, pc, c.p_m)[2])) for x in states]
        pc_new = c._project(states[2], w, pc, 1.0)
        after = [np.linalg.norm(np.array(c.window.terms(x, w, pc_new, c.p_m)[2])) for x in states]
        assert min(before) > 1e-2
        assert max(a / b for a, b in zip(after, before)) < floor


def test_replay_with_nodes_that_do_not_act():
    """A 0.1 s window on a 0.02 s grid has 5 steps for 6 hat nodes: the last node's value never
    acts and the nodal Hessian is singular; the projection (pseudo-inverse) still lowers the
    violation and leaves that node's value alone."""
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.1, grid_step=0.02, n_nodes=6,
                         replay_states=1, v_max_scale=0.0, jit=False)
    c.setup(0.0)
    w = np.zeros(0)
    x = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])
    c._remember(0.98 * x, w)
    before = np.linalg.norm(np.array(c.window.terms(x, w, c.p_c, c.p_m)[2]))
    pc = c._project(x, w, c.p_c, 1.0)
    assert np.all(np.isfinite(pc))
    assert np.linalg.norm(np.array(c.window.terms(x, w, pc, c.p_m)[2])) < 0.2 * before
    assert abs(np.array(c.window.nodal(x, w, pc))[0, -1]) < 1e-9


# --- Eq. 9: before learning the control is the reference LQR -------------------------------------
def test_zero_network_output_gives_reference_lqr_exactly():
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.5, learning_rate=0.0, jit=False)
    c.setup(0.0)
    K = lqr_gain(c.model, Q, R)  # independent reference: the team's LQR
    x0 = np.array([0.05, -0.02, 0.03, 0.1, -0.1, 0.05])  # |K x0| well inside the 50 N bound
    assert np.array_equal(np.array(c.window.nodal(x0, np.zeros(0), c.p_c)), np.zeros((1, 6)))
    for x in (x0, 0.3 * x0, np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0])):
        c.set_inputs(dict(zip(STATE_NAMES, x)))
        c.step(0.0, 0.01)
        assert c.outputs["force"] == pytest.approx(float(-(K @ x)[0]), rel=1e-12, abs=1e-12)
    # along the predicted window too: u_k = -K x_k
    _, _, X, U, _ = (np.array(a) for a in c.window.sweep(x0, np.zeros(0), c.p_c, c.p_m))
    assert np.allclose(U.ravel(), -(K @ X[:, :-1]).ravel(), rtol=1e-12, atol=1e-12)


def test_jit_and_interpreted_updates_agree():
    kw = dict(q=Q, r=R, prediction_window=0.4, adaptive=True, seed=2, defect_update="paper")
    a = NeuralController("a", jit=False, **kw)
    b = NeuralController("b", jit=True, **kw)
    a.setup(0.0)
    b.setup(0.0)
    rng = np.random.default_rng(0)
    pc = a.p_c + 0.1 * rng.normal(size=a.p_c.size)
    args = (np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0]), np.zeros(0), pc, a.p_m, 0.1, *a._buf, 0.1)
    for ya, yb in zip(a.window.adaptive_update(*args), b.window.adaptive_update(*args)):
        assert np.allclose(np.array(ya), np.array(yb), rtol=1e-10, atol=1e-12)


def test_gate_applies_the_correction_only_where_it_lowers_the_predicted_window_cost():
    """gate = true: u0 = u_ref(x0) + v0 where the window cost with the network's correction (the
    forward sweep at p_c) is below (1 - gate_margin) x the cost with the zero correction (zero
    output weights: the reference LQR alone), else u0 = u_ref(x0) exactly; random networks and
    states give both branches."""
    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.5, learning_rate=0.0, jit=False,
                         gate=True, gate_margin=0.01, v_max_scale=0.0)
    c.setup(0.0)
    K = lqr_gain(c.model, Q, R)
    n_w = c.net.n_out * c.net.hidden
    o = c.net.hidden * c.net.n_in
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(40):
        x0 = rng.normal(0.0, 0.05, 6)
        pc = c.p_c.copy()
        pc[o:o + n_w] = rng.normal(0.0, rng.choice([0.02, 0.3]), n_w)
        zero = pc.copy()
        zero[o:o + n_w] = 0.0
        J_on, J_off = (float(c.window.cost(x0, np.zeros(0), p, c.p_m)) for p in (pc, zero))
        out = c.window.update(x0, np.zeros(0), pc, c.p_m, 0.0)
        u_ref = float(-(K @ x0)[0])
        v0 = float(np.array(c.window.nodal(x0, np.zeros(0), pc))[0, 0])  # phi_k(0) = node 0
        on = J_on < 0.99 * J_off
        assert float(out[7]) == float(on)
        assert float(out[0]) == pytest.approx(u_ref + (v0 if on else 0.0), rel=1e-9, abs=1e-12)
        seen.add(on)
    assert seen == {True, False}


def test_parameter_errors():
    with pytest.raises(ValueError, match="unknown key 'components.ctrl.parameters.window'"):
        NeuralController("ctrl", q=Q, r=R, window=1.0)
    c = NeuralController("ctrl", q=Q, r=R, shape="cubic", jit=False)
    with pytest.raises(ValueError, match="unknown shape-function kind"):
        c.setup(0.0)
    c = NeuralController("ctrl", q=[1.0, 2.0], r=R, jit=False)
    with pytest.raises(ValueError, match="q: expected 6"):
        c.setup(0.0)
    assert "der_omega1" in NeuralController("c", q=Q, r=R, adaptive=True).inputs
    assert "der_omega1" not in NeuralController("c", q=Q, r=R).inputs


def test_settle_time_definition():
    t = np.arange(6) * 0.1
    assert settle_time(t, [0.0, 1.0, 0.5, 0.04, 0.01, 0.0]) == pytest.approx(0.3)
    assert settle_time(t, [1.0, 0.0, 0.0, 0.0, 0.0, 0.2]) is None  # still above at the end


# --- Fig. 6: transversality violation on the pendulum without mismatch ---------------------------
def test_fig6_transversality_norm_falls_and_settles_within_floor():
    """Fig. 6: the violation left in the control sent settles within the floor, and it is the
    learning's doing: from 0.5 s on, the nodal violation ||J_U|| of the applied control is at
    most 1 % of the reference LQR's at the same states (the zero network's, the learning-off
    twin's law, which stabilises this plant: test_zero_network_output_gives_reference_lqr_
    exactly and the twin test).  With learning_rate = 0 the ratio is 1 and the test fails (the
    decay of ||J_pc|| with the state alone passed the earlier form of this test)."""
    plant, params, cost = scenario_parts("pendulum_neural.toml")
    params["jit"] = True  # the window functions compiled once, cached by content
    c = NeuralController("ctrl", **params)
    applied = []
    step = c.step
    c.step = lambda t, h: (step(t, h), applied.append(c.outputs["nodal_gradient_norm_applied"]))
    T, X, U, N = closed_loop(c, plant, stop_time=2.5, norm="transversality_norm_applied")
    peak = N.max()
    assert N[-20:].max() < 0.01 * peak  # the violation falls by two orders of magnitude
    settle = settle_time(T, N)
    assert settle is not None and settle <= 1.0  # floor (paper: about 0.5 s)
    # the reference LQR's nodal violation at the same states (zero network)
    zero = c.net.initial_params
    late = np.nonzero(T >= 0.5 - 1e-9)[0][::10]
    lqr = np.array([np.linalg.norm(np.array(c.window.terms(X[k], np.zeros(0), zero, c.p_m)[2]))
                    for k in late])
    assert np.min(lqr) > 1e-6                      # the LQR is not optimal for the window
    assert np.max(np.array(applied)[late] / lqr) < 0.01
    # links within 10 % of the start angle (the cart returns more slowly)
    assert np.max(np.abs(X[-50:, 1:3])) < 0.1 * plant["theta1_0"]
    m = c.metrics()   # the component's own record also holds the init_outputs update at t0
    assert m["transversality_peak"] > 0
    assert m["update_time_median_ms"] > 0


def _mean_between(T, N, a, b):
    sel = (T >= a - 1e-9) & (T <= b + 1e-9)
    return float(np.mean(N[sel]))


def test_fig6_learning_beats_its_learning_off_twin():
    """Issue 14's Fig. 6 figures on an independent (CVODES) plant, from the scenario's start, over
    0.5-2 s: the mean ||J_pc|| of the applied control with learning is at most 0.2x its
    learning-off twin's (measured 3e-5x through cosim), and so is the regulation cost lower.  The
    network's violation on arrival at a new state, before that state's descent, trained on the
    earlier states only (replay_states = 3, affine projection), is also at most 0.2x the
    learning-off one (measured 0.0048x in ||J_pc||, 0.0030x in ||J_U||); with the paper's
    per-sample update alone (replay_states = 0) it is not (measured 1.31x and 1.07x)."""
    plant, params, cost = scenario_parts("pendulum_neural.toml")
    params["jit"] = True
    assert params["replay_states"] > 0
    runs = {}
    for label, over in (("on", {}), ("off", {"learning_rate": 0.0}),
                        ("per_sample", {"replay_states": 0})):
        c = NeuralController("ctrl", **{**params, **over})
        prior = []
        step = c.step
        c.step = lambda t, h: (step(t, h), prior.append((c.outputs["transversality_norm"],
                                                           c.outputs["nodal_gradient_norm"])))
        T, X, U, N = closed_loop(c, plant, stop_time=2.0, norm="transversality_norm_applied")
        P = np.array(prior)
        runs[label] = (_mean_between(T, N, 0.5, 2.0), _mean_between(T, P[:, 0], 0.5, 2.0),
                       _mean_between(T, P[:, 1], 0.5, 2.0),
                       regulation_cost(T, X, U, cost["q"], cost["r"]))
    on, off, per_sample = runs["on"], runs["off"], runs["per_sample"]
    assert off[0] > 1e-3                 # the LQR is not optimal for the window
    assert on[0] < 0.2 * off[0]          # the issue-14 floor, the control sent
    assert on[3] < off[3]
    assert on[1] < 0.2 * off[1] and on[2] < 0.2 * off[2]      # the network on arrival
    assert per_sample[1] > 0.5 * off[1] and per_sample[2] > 0.5 * off[2]


def test_twin_procedure_reports_each_figure_beside_its_learning_off_run(tmp_path):
    """scenarios/pendulum_neural.toml runs twice (the [procedure] "twin"): metrics.json holds the
    learning-off run's figures, equal to a plain run of the same file with learning_rate = 0."""
    from cosim.run.scenario_runner import run_scenario

    short = {"simulation.stop_time": 0.5}
    both = run_scenario(SCENARIOS / "pendulum_neural.toml", tmp_path / "twin", overrides=short)
    assert both.error is None
    m = both.metrics
    assert m["learning_off"]["set"] == {"components.ctrl.parameters.learning_rate": 0.0}
    assert (tmp_path / "twin" / "results.csv").is_file()
    assert (tmp_path / "twin" / "learning_off" / "results.csv").is_file()
    plain = {k: v for k, v in tomllib.loads((SCENARIOS / "pendulum_neural.toml").read_text()).items()
             if k != "procedure"}
    off = run_scenario({**plain, "base_dir": str(SCENARIOS)}, tmp_path / "plain",
                       overrides={**short, "components.ctrl.parameters.learning_rate": 0.0})
    for key in ("regulation_cost", "transversality_peak", "max_force"):
        assert m[f"{key}_learning_off"] == off.metrics[key]
        assert m["learning_off"][key] == off.metrics[key]
    assert m["regulation_cost"] != m["regulation_cost_learning_off"]   # learning did something
    assert "wall_time_s_learning_off" not in m                          # machine figures unpaired


@pytest.mark.slow
def test_fig6_full_run_learning_against_learning_off():
    """The whole 10 s scenario through cosim (the regression case's settings): the issue-14
    floor, transversality mean over 0.5-2 s at most 0.2x the learning-off twin's (measured
    4.1e-5x: 1.63e-7 against 3.99e-3), the network's violation on arrival at each new state too
    (measured 0.0048x in ||J_pc||, 0.0030x in ||J_U||) and a lower regulation cost (7.986
    against 8.109)."""
    from cosim.run.scenario_runner import run_scenario

    m = run_scenario(SCENARIOS / "pendulum_neural.toml", None).metrics
    assert m["transversality_mean"] <= 0.2 * m["transversality_mean_learning_off"]
    assert m["transversality_prior_mean"] <= 0.2 * m["transversality_prior_mean_learning_off"]
    assert m["nodal_prior_mean"] <= 0.2 * m["nodal_prior_mean_learning_off"]
    assert m["regulation_cost"] < m["regulation_cost_learning_off"]
    # the learning-off twin's applied and arriving violations are the same signal
    assert m["transversality_prior_mean_learning_off"] == m["transversality_mean_learning_off"]


def test_adaptive_model_learns_the_missing_joint_springs():
    """Model-level adaptation (Eqs. 3-8) on the Fig. 7 plant: after 2 s the defect network
    explains the spring torques in the last steering windows' plant data that the spring-less
    reference model misses (E of Eq. 6 with the learned p_m vs with the untrained network)."""
    from cosim.controllers.neural_control import defect_trainer

    plant, params, _ = scenario_parts("pendulum_window_sweep.toml")
    params["jit"] = True  # the window functions compiled once, cached by content
    c = NeuralController("ctrl", **params)
    closed_loop(c, plant, stop_time=2.0)
    untrained = NeuralController("fresh", **params)
    untrained.setup(0.0)
    error = defect_trainer(c.defect, c.model, c._buf[0].shape[1], 1, None)
    E_reference = float(error(untrained.p_m, *c._buf, 0.0)[1])  # W = b = 0: reference model
    E_learned = float(error(c.p_m, *c._buf, 0.0)[1])
    assert E_reference > 1e-3  # the springs are visible in the data
    assert E_learned < 0.05 * E_reference


def test_default_rls_defect_learns_the_missing_joint_springs():
    """The default defect update (recursive least squares on the output layer, linear term,
    anchored) on the Fig. 7 plant: after 2 s the network explains the spring torques the
    spring-less model misses on the run's last second, judged against the true plant's rates
    (cosim.models.pendulum with the springs), not the controller's own buffer (measured: 0.026 x
    the reference model's error; with defect_learning_rate = 0 it is 1.0 and the test fails,
    checked once by hand)."""
    plant, params, _ = scenario_parts("pendulum_neural_springs.toml")
    c = NeuralController("ctrl", **{**params, "jit": False})
    T, X, U, _ = closed_loop(c, plant, stop_time=2.0)
    assert c.p("defect_update") == "rls" and c.defect.linear and c.defect.anchored
    p = PendulumParams(**{k: v for k, v in plant.items() if not k.endswith("_0")})
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u")
    f = ca.Function("f", [x, u], [dynamics(x, u, p)])
    last = T >= 1.0
    Xdot = np.array([np.array(f(xi, ui)).ravel() for xi, ui in zip(X[last], U[last])])
    samples = c.defect.samples(X[last], Xdot, U[last][:, None])
    fresh = NeuralController("fresh", **{**params, "jit": False})
    fresh.setup(0.0)
    E_reference = c.defect.loss(samples, fresh.p_m)   # W = L = 0: the reference model
    E_learned = c.defect.loss(samples)
    assert E_reference > 1e-4  # the springs are visible in the data
    assert E_learned < 0.1 * E_reference, (E_learned, E_reference)


# --- Fig. 7: with joint springs, neural NMPC beats the LQR at the longest window ------------------
@pytest.mark.slow
def test_fig7_neural_cost_below_lqr_at_longest_window():
    plant, params, cost = scenario_parts("pendulum_window_sweep.toml")
    sweep = tomllib.loads((SCENARIOS / "pendulum_window_sweep.toml").read_text())["sweep"]
    params["prediction_window"] = max(sweep["window"])
    c = NeuralController("ctrl", **params)
    T, X, U, _ = closed_loop(c, plant, stop_time=10.0)
    J_neural = regulation_cost(T, X, U, cost["q"], cost["r"])
    K = lqr_gain(c.model, cost["q"], cost["r"])
    T, X, U, _ = closed_loop(None, plant, stop_time=10.0, lqr_K=K)
    J_lqr = regulation_cost(T, X, U, cost["q"], cost["r"])
    assert J_neural <= 0.95 * J_lqr, (J_neural, J_lqr)


# --- generic over ReducedModel: two controls, a measured disturbance ------------------------------
def toy_model():
    """Two coupled nonlinear oscillators driven by two controls and a disturbance w."""
    from cosim.models.reduced import ReducedModel

    x, u, w = ca.SX.sym("x", 4), ca.SX.sym("u", 2), ca.SX.sym("w", 1)
    xdot = ca.vertcat(x[2], x[3],
                      -2.0 * ca.sin(x[0]) + 0.5 * (x[1] - x[0]) - 0.1 * x[2] + u[0] + 0.3 * w,
                      -1.0 * x[1] ** 3 - 0.5 * (x[1] - x[0]) + u[1] - 0.2 * w * x[1])
    f = ca.Function("toy", [x, u, w], [xdot], ["x", "u", "w"], ["xdot"])
    return ReducedModel(name="toy", state_names=("a", "b", "va", "vb"), control_names=("ua", "ub"),
                        f=f, disturbance_names=("gust",), x_scale=[0.5, 0.5, 1, 1],
                        u_scale=[1.0, 2.0])


def test_generic_model_with_disturbance_gradient_and_reference_property():
    m = toy_model()
    c = NeuralController("ctrl", model=m, q=[1, 1, 0.1, 0.1], r=[0.1, 0.2], x_ref=[0.1, 0, 0, 0],
                         w_ref=[0.0], prediction_window=0.5, grid_step=0.05, n_nodes=3,
                         shape="constant", adaptive=True, learning_rate=0.0, jit=False)
    assert set(c.inputs) == {"a", "b", "va", "vb", "gust", "der_a", "der_b", "der_va", "der_vb"}
    assert {"ua", "ub", "transversality_norm", "update_time_ms"} <= set(c.outputs)
    c.setup(0.0)
    x0, w = np.array([0.3, -0.2, 0.1, 0.0]), np.array([0.5])
    c.set_inputs({**dict(zip(m.state_names, x0)), "gust": 0.5})
    c.step(0.0, 0.01)
    K = lqr_gain(m, [1, 1, 0.1, 0.1], [0.1, 0.2], x_ref=[0.1, 0, 0, 0])
    u_lqr = -(K @ (x0 - [0.1, 0, 0, 0]))
    assert [c.outputs["ua"], c.outputs["ub"]] == pytest.approx(u_lqr, rel=1e-12, abs=1e-12)
    rng = np.random.default_rng(5)
    pc = c.p_c + 0.2 * rng.normal(size=c.p_c.size)
    pm = c.p_m + 0.1 * rng.normal(size=c.p_m.size)
    g = np.array(c.window.sweep(x0, w, pc, pm)[1]).ravel()
    eps = 1e-6
    fd = np.array([(float(c.window.cost(x0, w, pc + eps * e, pm))
                    - float(c.window.cost(x0, w, pc - eps * e, pm))) / (2 * eps)
                   for e in np.eye(pc.size)])
    assert np.max(np.abs(fd)) > 1e-3
    assert np.max(np.abs(g - fd)) <= 1e-6 * np.max(np.abs(fd)) + 1e-9


def test_fig6_from_a_larger_start_runs_and_learning_lowers_the_cost():
    """Issue 24: from theta1 = 0.2, theta2 = -0.1 rad the replay's affine-projection step, then
    taken whole, left the network's linear range at t = 0.18 s (||delta p_c|| = 161, then 3e6)
    and the run stopped with a NaN window cost.  Halved until the network moves as its
    linearisation predicts, it runs, and learning lowers the regulation cost below its
    learning-off twin's (the reference LQR) over 1 s."""
    plant, params, cost = scenario_parts("pendulum_neural.toml")
    plant = {**plant, "theta1_0": 0.2, "theta2_0": -0.1}
    params["jit"] = True  # the window functions compiled once, cached by content
    J = {}
    for label, over in (("on", {}), ("off", {"learning_rate": 0.0})):
        c = NeuralController("ctrl", **{**params, **over})
        T, X, U, _ = closed_loop(c, plant, stop_time=1.0)
        assert np.all(np.isfinite(X)) and T[-1] == pytest.approx(1.0)
        J[label] = regulation_cost(T, X, U, cost["q"], cost["r"])
    assert J["on"] < 0.95 * J["off"], J


def test_paper_variant_is_eqs_9_to_16_as_printed():
    """variant = "paper": no terminal cost (lambda_N = 0, Eq. 13b), one fixed-eta step of Eq. 14
    per update without trust region, no defect bound, no replay; a conflicting key is an error."""
    from cosim.controllers.neural_variants import PAPER_FORM

    c = NeuralController("ctrl", q=Q, r=R, prediction_window=0.6, variant="paper", jit=False)
    assert {k: c.p(k) for k in PAPER_FORM} == {**PAPER_FORM, "terminal_weight": "none"}
    c.setup(0.0)
    x0, w = np.array([0.0, 0.1, -0.05, 0.0, 0.2, 0.0]), np.zeros(0)
    rng = np.random.default_rng(1)
    pc = c.p_c + 0.05 * rng.normal(size=c.p_c.size)
    _, _, X, _, Lam = (np.array(a) for a in c.window.sweep(x0, w, pc, c.p_m))
    assert np.allclose(Lam[:, -1], 0.0)
    g = np.array(c.window.sweep(x0, w, pc, c.p_m)[1]).ravel()
    eta = 3.0   # large: a trust region (max_step) or a Cauchy length would change the step
    assert np.allclose(np.array(c.window.update(x0, w, pc, c.p_m, eta)[1]).ravel(), pc - eta * g)
    assert c.net.bound is None and c._replay == []
    d = NeuralController("ctrl", q=Q, r=R, jit=False)   # the default: trust region and bound
    d.setup(0.0)
    assert d.p("max_step") == 0.5 and np.allclose(d.net.bound, 0.3 * d.model.u_scale[0])
    with pytest.raises(ValueError, match="variant = \"paper\".*fixes replay_states"):
        NeuralController("ctrl", q=Q, r=R, variant="paper", replay_states=3)


@pytest.mark.slow
def test_default_settings_beat_the_learning_off_twin_on_an_untuned_damped_plant():
    """Default learning settings (nothing tuned for this plant) on the pendulum with joint
    dampers (0.05 N m s/rad) and cart friction (1 N s/m) that the model lacks, adaptive model
    on: the 10 s cost is below the learning-off twin's (the reference LQR, which stabilises this
    plant), here on an independent CVODES plant.  Through cosim (benchmarks/neural_cases.py,
    case damp): 6.957 against 8.671; the LQR with a disturbance observer gets 21.42."""
    q, r = [10.0, 100.0, 100.0, 1.0, 1.0, 1.0], [0.1]
    plant = {"theta1_0": 0.1, "c1": 0.05, "c2": 0.05, "cart_friction": 1.0}
    params = dict(q=q, r=r, u_min=[-50.0], u_max=[50.0], prediction_window=1.5, adaptive=True)
    J = {}
    for label, over in (("on", {}), ("off", {"learning_rate": 0.0, "defect_learning_rate": 0.0})):
        c = NeuralController("ctrl", **params, **over)
        T, X, U, _ = closed_loop(c, plant, stop_time=10.0)
        J[label] = regulation_cost(T, X, U, q, r)
    K = lqr_gain(c.model, q, r)
    T, X, U, _ = closed_loop(None, plant, stop_time=10.0, lqr_K=K)
    assert J["off"] == pytest.approx(regulation_cost(T, X, U, q, r), rel=1e-6)  # twin = LQR
    assert np.max(np.abs(X[-50:, 1:3])) < 0.01                                  # which stabilises
    assert J["on"] < 0.97 * J["off"], J


@pytest.mark.slow
def test_fig7_default_settings_below_the_learning_off_twin():
    """scenarios/pendulum_neural_springs.toml (Fig. 7 plant, default learning settings) on an
    independent CVODES plant: the 10 s cost is below the learning-off twin's, the LQR of the
    spring-less model (benchmarks/neural_cases.py f7: 2.845 against 3.269; LQR + observer 2.838)."""
    plant, params, cost = scenario_parts("pendulum_neural_springs.toml")
    J = {}
    for label, over in (("on", {}), ("off", {"learning_rate": 0.0, "defect_learning_rate": 0.0})):
        c = NeuralController("ctrl", **{**params, **over})
        T, X, U, _ = closed_loop(c, plant, stop_time=10.0)
        J[label] = regulation_cost(T, X, U, cost["q"], cost["r"])
    assert J["on"] < 0.99 * J["off"], J
