"""NMPCController (cosim.controllers.mpc.controller) in closed loop with an independent plant: RK4 on
cosim.models.pendulum with joint springs the controller's reduced model lacks."""
import tomllib
from importlib.metadata import entry_points
from pathlib import Path

import casadi as ca
import control
import numpy as np
import pytest

from cosim.controllers.mpc.controller import NMPCController
from cosim.models.pendulum import STATE_NAMES, PendulumParams, dynamics, linearize

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "scenarios" / "pendulum_nmpc_adaptive.toml"
Q = np.diag([10.0, 50.0, 50.0, 1.0, 1.0, 1.0])
R = np.diag([0.1])


def plant_step(p: PendulumParams, h: float, sub: int = 10) -> ca.Function:
    """(x, u) -> (x after h, xdot there) by RK4 with ``sub`` sub-steps."""
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 1)
    f = lambda z: dynamics(z, u, p)
    xk, hs = x, h / sub
    for _ in range(sub):
        k1 = f(xk); k2 = f(xk + hs / 2 * k1); k3 = f(xk + hs / 2 * k2); k4 = f(xk + hs * k3)
        xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_step", [x, u], [xk, dynamics(xk, u, p)])


def closed_loop(ctrl, plant: PendulumParams, x0, stop_time, h=0.02):
    """The master's gauss-seidel semantics: the controller samples x(t) and holds its command
    over [t, t + h).  Returns the regulation cost int x'Qx + u'Ru dt, states, commands."""
    F = plant_step(plant, h)
    x = np.array(x0, float)
    xd = np.array(ca.Function("f0", [], [dynamics(ca.DM(x), ca.DM([0.0]), plant)])()["o0"]).ravel()

    def feed(x, xd):
        d = {s: float(v) for s, v in zip(STATE_NAMES, x)}
        d.update({f"der_{s}": float(v) for s, v in zip(STATE_NAMES, xd)})
        ctrl.set_inputs(d)

    ctrl.setup(0.0)
    feed(x, xd)
    ctrl.init_outputs(0.0)
    J, X, U = 0.0, [x], []
    for k in range(int(round(stop_time / h))):
        feed(x, xd)
        ctrl.step(k * h, h)
        u = np.array([ctrl.outputs["force"]])
        xn, xd = (np.array(v).ravel() for v in F(x, u))
        J += h * (0.5 * (x @ Q @ x + xn @ Q @ xn) + u @ R @ u)
        x = xn
        X.append(x); U.append(u)
    return J, np.array(X), np.array(U)


def scenario_parameters():
    sc = tomllib.loads(SCENARIO.read_text())
    return sc, dict(sc["components"]["ctrl"]["parameters"])


def test_registered_and_scenario_parameters_accepted():
    eps = {e.name: e.value for e in entry_points(group="cosim.controllers")}
    assert eps.get("nmpc") == "cosim.controllers.mpc.controller:NMPCController"
    sc, params = scenario_parameters()
    c = NMPCController("ctrl", **params)
    assert {"x", "der_omega2"} <= set(c.inputs) and {"force", "solve_time_ms",
                                                       "prediction_error"} <= set(c.outputs)
    # the scenario connects every state and rate the controller reads
    dests = {conn.split("->")[1].strip() for conn in sc["connections"]} - {"plant.force"}
    assert {f"ctrl.{n}" for n in c.inputs} == dests
    assert sc["components"]["ctrl"]["controller"] == "nmpc"
    for key in ("regulation_cost",):
        assert key in sc["metrics"]


def test_bad_settings_are_rejected_with_names():
    with pytest.raises(ValueError, match="unknown key .*horizon.*did you mean 'control_horizon'"):
        NMPCController("ctrl", horizon=3)
    with pytest.raises(ValueError, match="fallback' must be one of 'lqr', 'hold'"):
        NMPCController("ctrl", fallback="pid")
    c = NMPCController("ctrl", prediction_window=1.0, grid_step=0.03)
    with pytest.raises(ValueError, match="multiple of grid_step"):
        c.setup(0.0)


def test_nominal_plant_is_regulated_and_predicted_exactly():
    c = NMPCController("ctrl", prediction_window=1.0, steering_window=0.02, grid_step=0.05,
                       q=np.diag(Q).tolist(), r=[0.1], terminal_weight="lqr", solver="sqp")
    J, X, U = closed_loop(c, PendulumParams(), [0, 0.1, -0.05, 0, 0, 0], 3.0)
    m = c.metrics()
    assert m["solver_failures"] == 0 and m["n_solves"] == 150
    assert np.abs(X[-1]).max() < 0.1 and np.abs(X[-1, 1:3]).max() < 0.02
    assert np.abs(U).max() <= 50.0 + 1e-9
    # the reduced model is the plant: the one-window prediction error is integrator-level
    assert m["prediction_error_first"] < 1e-6 and m["prediction_error_last"] < 1e-6
    assert m["solve_time_p95_ms"] >= m["solve_time_median_ms"] > 0


def test_forced_solver_failure_applies_lqr_fallback_and_counts_it():
    A, B = linearize()
    K = control.lqr(A, B, Q, R)[0]                      # independent of controllers/lqr.py
    c = NMPCController("ctrl", prediction_window=1.0, steering_window=0.02, grid_step=0.05,
                       q=np.diag(Q).tolist(), r=[0.1], solver="ipopt", max_iter=1,
                       fallback="lqr")
    F = plant_step(PendulumParams(), 0.02)
    c.setup(0.0)
    x = np.array([0.0, 0.15, -0.1, 0.0, 0.0, 0.0])
    forces = []
    for k in range(10):
        c.set_inputs({s: float(v) for s, v in zip(STATE_NAMES, x)})
        c.init_outputs(0.0) if k == 0 else c.step(k * 0.02, 0.02)
        if k == 0:
            c.step(0.0, 0.02)
        u = c.outputs["force"]
        assert np.isclose(u, np.clip(-(K @ x)[0], -50, 50), rtol=1e-9, atol=1e-9)
        forces.append(u)
        x = np.array(F(x, [u])[0]).ravel()
    m = c.metrics()
    assert m["solver_failures"] == m["n_solves"] == 10
    assert len(set(np.round(forces, 6))) > 5            # feedback, not a frozen value


def test_hold_fallback_keeps_the_last_command():
    c = NMPCController("ctrl", prediction_window=1.0, steering_window=0.02, grid_step=0.05,
                       solver="ipopt", max_iter=1, fallback="hold", u_ref=[3.0])
    c.setup(0.0)
    c.set_inputs({"theta1": 0.2})
    c.init_outputs(0.0)
    assert c.outputs["force"] == 3.0                   # first window: u_ref
    c.set_inputs({"theta1": 0.1}); c.step(0.0, 0.02); c.step(0.02, 0.02)
    assert c.outputs["force"] == 3.0 and c.metrics()["solver_failures"] == 2


def test_steering_window_applies_the_plan_between_solves():
    c = NMPCController("ctrl", prediction_window=0.6, steering_window=0.06, grid_step=0.03,
                       control_horizon=0.3, q=np.diag(Q).tolist(), r=[0.1], solver="sqp")
    J, X, U = closed_loop(c, PendulumParams(), [0, 0.05, 0, 0, 0, 0], 0.6)
    assert c.metrics()["n_solves"] == 10                # t = 0, 0.06, ..., 0.54 (steps to 0.58)
    # inside a window the commands follow the solved grid: 3 steps of 0.02 over 2 cells of 0.03
    first = U[:3, 0]
    assert first[0] == first[1] != first[2]


def _scenario_plant():
    sc, params = scenario_parameters()
    plant = PendulumParams(**{k: v for k, v in sc["components"]["plant"]["parameters"].items()
                              if not k.endswith("_0")})
    x0 = [sc["components"]["plant"]["parameters"].get(f"{s}_0", 0.0) for s in STATE_NAMES]
    assert plant.k1 > 0 and plant.k2 > 0
    return params, plant, x0


def _adaptive_run(stop_time, **change):
    """The scenario's adaptive NMPC (paper update, its tuned settings) with ``change``."""
    params, plant, x0 = _scenario_plant()
    c = NMPCController("ctrl", **{**params, **change})
    J, X, U = closed_loop(c, plant, x0, stop_time)
    return J, c.metrics(), X


#: LQR weights for which the spring-less model's LQR is robustly stable on the spring plant
#: (closed-loop poles of the linearised plant at most -0.39 1/s; with the scenario's q, r: +0.17)
ROBUST_Q, ROBUST_R = [10.0, 50.0, 50.0, 10.0, 1.0, 1.0], [0.01]


def _robust_lqr(stop_time):
    """The stabilising non-learning baseline on the same plant, start and metric."""
    from cosim.controllers.lqr import LQRController

    _, plant, x0 = _scenario_plant()
    c = LQRController("lqr", model="pendulum", q=ROBUST_Q, r=ROBUST_R)
    J, X, _ = closed_loop(c, plant, x0, stop_time)
    return J, X


def test_robust_lqr_baseline_is_stabilising():
    from cosim.controllers.lqr import linearization, lqr_gain
    from cosim.models.pendulum import reduced_model

    _, plant, _ = _scenario_plant()
    A, B = linearization(reduced_model(plant), np.zeros(6), np.zeros(1))
    K = lqr_gain(reduced_model(), ROBUST_Q, ROBUST_R)
    assert np.linalg.eigvals(A - B @ K).real.max() < -0.3
    K0 = lqr_gain(reduced_model(), np.diag(Q), np.diag(R))      # the scenario's own weights
    assert np.linalg.eigvals(A - B @ K0).real.max() > 0.1       # not robust: +0.17


def test_adaptive_network_learns_the_springs_short_run():
    """The paper's update (scenario settings): what the network learned, on the same windows
    as the zero network (prequential, so it cannot pass with learning off: no network)."""
    J_on, m_on, X_on = _adaptive_run(2.5)
    assert m_on["solver_failures"] == 0
    assert m_on["prediction_error_last"] <= 0.5 * m_on["prediction_error_first"]
    assert m_on["training_loss_last"] < 0.1 * m_on["training_loss_first"]
    # the same last-fifth windows predicted by the zero network: to first order the reference
    # model's end-of-window error is Ts x the true defect (constant over a 0.02 s window), so
    # its ratio to Ts x RMS(defect) is about 1; the trained network removes most of it
    assert 0.8 < m_on["prediction_error_untrained_last_rel"] < 1.2
    assert m_on["prediction_error_last"] < 0.5 * m_on["prediction_error_untrained_last"]
    assert m_on["prediction_error_last_rel"] == pytest.approx(
        m_on["prediction_error_untrained_last_rel"] * m_on["prediction_error_last"]
        / m_on["prediction_error_untrained_last"], rel=1e-9)


def test_rls_adaptive_nmpc_beats_the_stabilising_lqr_short_run():
    """defect_update = "rls", its defaults: 2.5 s, cost at most 0.85 x the robust LQR's
    (measured 11.9 against 16.2; learning off: 28.2, the NMPC alone is not robust here)."""
    J_lqr, X_lqr = _robust_lqr(2.5)
    assert np.abs(X_lqr[-50:, 1:3]).max() < 0.1            # the baseline holds the pendulum
    J_on, m_on, X_on = _adaptive_run(2.5, defect_update="rls")
    assert m_on["solver_failures"] == 0
    assert J_on <= 0.85 * J_lqr
    assert m_on["prediction_error_last"] < m_on["prediction_error_untrained_last"]


@pytest.mark.slow
def test_adaptive_scenario_full_length():
    J_lqr, X_lqr = _robust_lqr(5.0)
    assert np.abs(X_lqr[-1, 1:3]).max() < 0.02
    # the paper's update with the scenario's settings: it learns the springs (issue 14 floor on
    # the same data: the final network at most 0.3 x the zero network)
    J_on, m_on, X_on = _adaptive_run(5.0)
    assert m_on["prediction_error_last"] <= 0.5 * m_on["prediction_error_first"]
    assert np.abs(X_on[-1, 1:3]).max() < 0.05
    assert m_on["prediction_error_last"] <= 0.3 * m_on["prediction_error_untrained_last"]
    # the output-layer RLS with its defaults beats the stabilising LQR (12.5 against 16.3)
    J_rls, m_rls, X_rls = _adaptive_run(5.0, defect_update="rls")
    assert J_rls <= 0.85 * J_lqr
    assert np.abs(X_rls[-1, 1:3]).max() < 0.05


def test_steering_window_must_be_a_multiple_of_the_step():
    from cosim.core.component import ComponentError
    c = NMPCController("ctrl", prediction_window=0.5, steering_window=0.05, grid_step=0.05)
    c.setup(0.0)
    c.init_outputs(0.0)
    with pytest.raises(ComponentError, match="multiple of the component step"):
        c.step(0.0, 0.02)


def test_set_point_change_by_parameter_event():
    """x_ref is read at every solve, so an event (set_parameter) moves the set point."""
    c = NMPCController("ctrl", prediction_window=1.0, steering_window=0.04, grid_step=0.04,
                       q=np.diag(Q).tolist(), r=[0.1], terminal_weight="lqr", solver="sqp")
    F = plant_step(PendulumParams(), 0.02)
    c.setup(0.0)
    x = np.zeros(6)
    c.set_inputs({s: 0.0 for s in STATE_NAMES})
    c.init_outputs(0.0)
    for k in range(300):
        if k == 25:
            c.set_parameter("x_ref", [0.5, 0, 0, 0, 0, 0])
        c.set_inputs({s: float(v) for s, v in zip(STATE_NAMES, x)})
        c.step(k * 0.02, 0.02)
        x = np.array(F(x, [c.outputs["force"]])[0]).ravel()
        if k == 24:
            assert np.abs(x).max() < 1e-9                # at rest on the old set point
    assert abs(x[0] - 0.5) < 0.05 and np.abs(x[1:3]).max() < 0.01
    assert c.metrics()["solver_failures"] == 0


def test_low_passed_training_waits_for_the_filter_to_settle():
    """``train_lowpass``: the filter starts at rest at the first sample, which it treats as the
    whole past; the controller trains on no row before that start-up has decayed to 2 %
    (``SampleLowpass.settle_samples``).  Targets replaced by a zero-mean oscillation at 16 x the
    corner that starts at its peak (as the turbine's measured rotor acceleration does, README
    issue 15): every target row trained on must stay within the Butterworth's gain there,
    (wc / w)^2 = 0.0039 of the amplitude, plus the 2 % start-up residue -- before, the peak
    entered the fit at gain 1 (a +0.1 rad/s^2 rotor bias and failed solves on the turbine)."""
    sc, params = scenario_parameters()
    plant = PendulumParams(**{k: v for k, v in sc["components"]["plant"]["parameters"].items()
                              if not k.endswith("_0")})
    x0 = [sc["components"]["plant"]["parameters"].get(f"{s}_0", 0.0) for s in STATE_NAMES]
    wc, amp, h = 5.0, 0.5, 0.02
    c = NMPCController("ctrl", **{**params, "adaptive": True, "train_lowpass": wc})
    seen, rows = [], [0]
    orig = type(c)._network

    def network(self):
        net = orig(self)
        s, t = net.samples, net.train_step

        def samples(*a):
            I, T = s(*a)
            k = rows[0] + np.arange(len(I))
            rows[0] += len(I)
            return I, amp * np.cos(16 * wc * h * k)[:, None] * np.ones((1, T.shape[1]))

        net.samples = samples
        net.train_step = lambda b, iterations=1: seen.append((rows[0], b)) or t(b, iterations)
        return net

    c._network = network.__get__(c)
    closed_loop(c, plant, x0, 1.6)
    n_settle = c.train_filter.settle_samples
    assert 0.9 * 3.91 / (0.707 * wc) < n_settle * h < 1.2 * 3.91 / (0.707 * wc)
    assert seen and seen[0][0] > n_settle           # nothing trained on before it
    assert len(seen[0][1][0]) <= seen[0][0] - n_settle
    T = np.vstack([b[1] for _, b in seen])
    assert np.abs(T).max() < (0.02 + 0.01) * amp


def test_low_passed_training_still_learns_the_static_spring_defect():
    """``train_lowpass``: the network trains on low-passed inputs and targets.  The pendulum's
    missing springs are a static linear defect, which the same filter on both sides keeps, so
    the network still learns it (against the zero network on the same windows); the batches it
    trains on are the unfiltered samples of the run through one Butterworth pass."""
    from scipy import signal

    sc, params = scenario_parameters()
    plant = PendulumParams(**{k: v for k, v in sc["components"]["plant"]["parameters"].items()
                              if not k.endswith("_0")})
    x0 = [sc["components"]["plant"]["parameters"].get(f"{s}_0", 0.0) for s in STATE_NAMES]
    c = NMPCController("ctrl", **{**params, "adaptive": True, "train_lowpass": 60.0})
    raw, seen = [], []
    orig_samples = type(c)._network

    def network(self):
        net = orig_samples(self)
        s, t = net.samples, net.train_step
        net.samples = lambda *a: raw.append(s(*a)) or raw[-1]
        net.train_step = lambda b, iterations=1: seen.append(b) or t(b, iterations)
        return net

    c._network = network.__get__(c)
    closed_loop(c, plant, x0, 2.5)
    m = c.metrics()
    # measured: 0.51x (unfiltered training: 0.38x; a 20 rad/s corner, inside the pendulum's
    # closed-loop band, lags the samples and the network predicts worse than the zero network)
    assert m["prediction_error_last"] < 0.6 * m["prediction_error_untrained_last"]
    I = np.vstack([r[0] for r in raw])
    b, a = signal.butter(2, 60.0 / (2 * np.pi), fs=1 / 0.02)
    want = signal.lfilter(b, a, I, axis=0, zi=np.outer(signal.lfilter_zi(b, a), I[0]))[0]
    np.testing.assert_allclose(seen[-1][0], want[-len(seen[-1][0]):], rtol=1e-9, atol=1e-12)
