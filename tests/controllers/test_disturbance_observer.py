"""cosim.controllers.disturbance_observer with the LQR: offset-free control against analytic
steady states, the Kalman gain against python-control's dlqe and scipy's DARE on an augmented
model built here, the Pannocchia & Rawlings detectability test, and the pendulum FMU with joint
springs the LQR's model lacks."""
from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import solve_discrete_are
from scipy.signal import cont2discrete

from cosim.controllers.disturbance_observer import default_disturbance_states, kalman_gain, target_map
from cosim.controllers.lqr import LQRController
from cosim.models import reduced_model
from cosim.models.reduced import ReducedModel

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
M, K_SPRING, C_DAMP = 2.0, 3.0, 0.4          # mass kg, spring N/m, damper N s/m
A = np.array([[0.0, 1.0], [-K_SPRING / M, -C_DAMP / M]])
B = np.array([[0.0], [1.0 / M]])
DT = 0.05


def spring_mass(A=A) -> ReducedModel:
    A = np.asarray(A, float)
    x, u, w = ca.SX.sym("x", 2), ca.SX.sym("u", 1), ca.SX.sym("w", 0)
    f = ca.Function("f", [x, u, w], [ca.mtimes(ca.DM(A), x) + ca.mtimes(ca.DM(B), u)])
    return ReducedModel("spring_mass", ("p", "v"), ("force",), f)


@pytest.fixture(autouse=True)
def _spring_mass_registered(monkeypatch):
    """``model = "spring_mass"`` (with an optional ``A``) names the linear model above."""
    import cosim.controllers.lqr as lqr  # its load_model looks models up by name

    named = lqr.reduced_model

    def reduced(name, **params):
        return spring_mass(np.asarray(params["A"])) if name == "spring_mass" else named(name, **params)

    monkeypatch.setattr(lqr, "reduced_model", reduced)


def closed_loop(ctrl, d_in=0.0, d_rate=(0.0, 0.0), steps=600, x0=(0.3, 0.0)):
    """Exact ZOH simulation of the linear plant xdot = A x + B (u + d_in) + d_rate under ``ctrl``
    sampled every DT; returns the final state and the controller's last outputs."""
    G = np.hstack([B, np.eye(2)])
    Ad, Gd, *_ = cont2discrete((A, G, np.eye(2), np.zeros((2, 3))), DT, method="zoh")
    x = np.array(x0, float)
    ctrl.set_inputs({n: v for n, v in zip(("p", "v"), x) if n in ctrl.inputs})
    ctrl.init_outputs(0.0)
    for k in range(steps):
        ctrl.set_inputs({n: v for n, v in zip(("p", "v"), x) if n in ctrl.inputs})
        ctrl.step(k * DT, DT)
        u = ctrl.outputs["force"]
        x = Ad @ x + Gd @ np.concatenate([[u + d_in], d_rate])
    return x, dict(ctrl.outputs)


def lqr(**kw) -> LQRController:
    c = LQRController("ctrl", model="spring_mass", model_parameters={"A": A.tolist()}, q=[10.0, 1.0], r=[0.1], **kw)
    c.setup(0.0)
    return c


def test_input_disturbance_offset_without_and_none_with_observer():
    d = 1.5  # N, constant force on the mass
    plain = lqr()
    x, _ = closed_loop(plain, d_in=d)
    K1 = plain.K[0, 0]
    # by hand: 0 = A x + B (-K x + d)  ->  v = 0,  p = d / (k + K1)
    np.testing.assert_allclose(x, [d / (K_SPRING + K1), 0.0], atol=1e-9)
    assert abs(x[0]) > 0.05  # a real offset
    x, out = closed_loop(lqr(disturbance_observer=True), d_in=d)
    np.testing.assert_allclose(x, [0.0, 0.0], atol=1e-9)
    assert out["d_hat[0]"] == pytest.approx(d / M, rel=1e-8)  # the disturbance on vdot, m/s^2
    assert out["force"] == pytest.approx(-d, rel=1e-8)
    # the same disturbance modelled on the input channel (matched): estimated in N
    x, out = closed_loop(lqr(disturbance_observer=True, disturbance_states=["force"]), d_in=d)
    np.testing.assert_allclose(x, [0.0, 0.0], atol=1e-9)
    assert out["d_hat[0]"] == pytest.approx(d, rel=1e-8)


def test_unmatched_rate_disturbance_holds_position_with_velocity_offset():
    # a bias on pdot (unmatched): the only steady state with p = 0 has v = -b; the target finds it
    b = 0.2
    x, out = closed_loop(lqr(disturbance_observer=True, disturbance_states=["p", "v"]),
                         d_rate=(b, 0.0))
    np.testing.assert_allclose(x, [0.0, -b], atol=1e-9)
    np.testing.assert_allclose([out["d_hat[0]"], out["d_hat[1]"]], [b, 0.0], atol=1e-9)


def test_estimate_converges_with_partial_measurement():
    # only the position is measured: v and d come from the Kalman filter
    d = -0.8
    x, out = closed_loop(lqr(disturbance_observer=True, measured_states=["p"]), d_in=d)
    np.testing.assert_allclose(x, [0.0, 0.0], atol=1e-8)
    assert out["d_hat[0]"] == pytest.approx(d / M, rel=1e-6)
    assert out["x_hat[1]"] == pytest.approx(x[1], abs=1e-8)


def test_gain_equals_dlqe_and_dare_on_augmented_model():
    c = lqr(disturbance_observer=True, measured_states=["p"], observer_q=[0.5],
            observer_qx=[1e-4, 2e-4], observer_r=[1e-3])
    closed_loop(c, steps=2)
    obs = c.observer
    Ad, Gd, *_ = cont2discrete((A, np.hstack([B, [[0.0], [1.0]]]), np.eye(2), np.zeros((2, 2))),
                               DT, method="zoh")
    Aa = np.block([[Ad, Gd[:, 1:]], [np.zeros((1, 2)), np.eye(1)]])
    Ca = np.array([[1.0, 0.0, 0.0]])
    Qw, Rv = np.diag([1e-4, 2e-4, 0.5]), np.array([[1e-3]])
    import control

    L_pred, P_ref, _ = control.dlqe(Aa, np.eye(3), Ca, Qw, Rv)
    np.testing.assert_allclose(obs.Aa, Aa, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(obs.P, P_ref, rtol=1e-8)
    np.testing.assert_allclose(obs.Aa @ obs.L, L_pred, rtol=1e-8)  # dlqe's is the predictor gain
    P = solve_discrete_are(Aa.T, Ca.T, Qw, Rv)
    np.testing.assert_allclose(obs.L, P @ Ca.T @ np.linalg.inv(Ca @ P @ Ca.T + Rv), rtol=1e-8)
    L, _ = kalman_gain(Aa, Ca, Qw, Rv)
    assert np.max(np.abs(np.linalg.eigvals(Aa - Aa @ L @ Ca))) < 1.0


def test_target_map_is_the_lexicographic_steady_state():
    # A dx + B du = b with p weighted: p held at 0 where possible, least force otherwise
    T = target_map(A, B, np.diag([10.0, 1.0]), np.diag([0.1]))
    b = np.array([0.0, 0.7])                   # p = v = 0 with u = M b_v
    np.testing.assert_allclose(T @ b, [0.0, 0.0, M * 0.7], atol=1e-12)
    b = np.array([0.3, 0.0])                   # v = 0.3 is forced; p = 0, u = c v
    np.testing.assert_allclose(T @ b, [0.0, 0.3, C_DAMP * 0.3], atol=1e-12)


def test_default_disturbance_states_are_the_rate_rows():
    assert default_disturbance_states(reduced_model("pendulum")) == ["v", "omega1", "omega2"]
    assert default_disturbance_states(spring_mass()) == ["v"]


def test_estimate_outputs_carry_units():
    from cosim.controllers.mpc.controller import NMPCController

    c = LQRController("ctrl", q=[1.0] * 6, r=[1.0], disturbance_observer=True,
                      measured_states=["x", "theta1", "theta2"],
                      disturbance_states=["force", "omega1", "omega2"])
    assert {k: v for k, v in c.units.items() if "hat" in k} == {
        "d_hat[0]": "N", "d_hat[1]": "rad/s2", "d_hat[2]": "rad/s2",
        "x_hat[3]": "m/s", "x_hat[4]": "rad/s", "x_hat[5]": "rad/s"}
    assert set(c.inputs) == {"x", "theta1", "theta2"}
    n = NMPCController("ctrl", disturbance_observer=True)
    assert [n.units[f"d_hat[{j}]"] for j in range(3)] == ["m/s2", "rad/s2", "rad/s2"]


def test_undetectable_disturbance_models_rejected_in_one_line():
    # x1' = x2 + d, x2' = -k x1 + u (no damping), x1 measured: a bias on x1' looks like x2
    A0 = np.array([[0.0, 1.0], [-K_SPRING / M, 0.0]])
    cases = [
        (dict(model_parameters={"A": A0.tolist()}, disturbance_states=["p"], measured_states=["p"]),
         r"not detectable \(Pannocchia & Rawlings 2003: rank \[\[A, Bd\], \[C, 0\]\] = 2 < nx \+ nd = 3\)"),
        (dict(model_parameters={"A": [[0.0, 1.0], [0.0, 0.0]]}, measured_states=["v"]),
         r"mode 0 of the model is not seen by the measured_states"),
        (dict(model_parameters={"A": A.tolist()}, disturbance_states=["p", "v"],
              measured_states=["p"]),
         r"2 disturbances need at least 2 measured states, got 1"),
    ]
    for kw, msg in cases:
        with pytest.raises(ValueError, match=msg) as exc:
            LQRController("ctrl", model="spring_mass", q=[10.0, 1.0], r=[0.1],
                          disturbance_observer=True, **kw)
        assert "\n" not in str(exc.value)


@pytest.mark.parametrize("kw, msg", [
    (dict(disturbance_states=["w"]), "unknown disturbance state.*controls: force"),
    (dict(disturbance_states=["v", "v"]), "lists a state twice"),
    (dict(disturbance_states=[]), "disturbance_states is empty"),
    (dict(measured_states=["q"]), "measured_states must name distinct states"),
    (dict(observer_r=[0.0]), "observer_r must be > 0"),
    (dict(observer_q=[1.0, 2.0]), "observer_q: expected 1 values, got 2"),
    (dict(observer_qx=[-1.0]), "observer_qx must be >= 0"),
    (dict(observer_q=1.0), "observer_q"),
])
def test_bad_observer_settings_one_line(kw, msg):
    with pytest.raises(ValueError, match=msg) as exc:
        LQRController("ctrl", model="spring_mass", model_parameters={"A": A.tolist()},
                      q=[10.0, 1.0], r=[0.1], disturbance_observer=True, **kw)
    assert "\n" not in str(exc.value)


def test_observer_off_keeps_the_plain_law_and_outputs():
    plain, off = lqr(), lqr(disturbance_observer=False, observer_q=[5.0])
    assert list(off.outputs) == ["force"] and off.observer is None
    np.testing.assert_array_equal(closed_loop(plain, d_in=0.3)[0], closed_loop(off, d_in=0.3)[0])


def _pendulum_cost(tmp_path, name, *sets):
    from cosim.run.scenario_runner import run_scenario

    out = tmp_path / name
    run_scenario(SCENARIOS / "pendulum_lqr.toml", out, plots=False, overrides=[
        "components.plant.parameters.k1=0.5", "components.plant.parameters.k2=0.5", *sets])
    return json.loads((out / "metrics.json").read_text())


def test_pendulum_fmu_with_joint_springs_observer_lowers_cost(tmp_path):
    """Springs k1 = k2 = 0.5 N m/rad in the FMU, none in the LQR's model (Bottasso et al. 2006,
    Fig. 7's mismatch), 5 s from theta1 = 0.1 rad: the plain LQR keeps oscillating (measured:
    cost 5.34, final |x| 0.36), the observer settles (3.34, 0.003)."""
    plain = _pendulum_cost(tmp_path, "plain")
    observed = _pendulum_cost(tmp_path, "observed",
                              "components.ctrl.parameters.disturbance_observer=true")
    assert observed["regulation_cost"] < 0.8 * plain["regulation_cost"]
    assert observed["final_state_norm"] < 0.1 * plain["final_state_norm"]


# --- NMPC (cosim.controllers.mpc.offset_free) ---------------------------------------------------

def _nmpc_with_force_offset(d, stop_time, **kw):
    """NMPC on test_nmpc's RK4 pendulum (nominal parameters) whose force input carries a constant
    offset d (N); returns the final state and the controller."""
    from cosim.controllers.mpc.controller import NMPCController
    from cosim.models.pendulum import PendulumParams
    from tests.controllers import test_nmpc

    c = NMPCController("ctrl", prediction_window=0.5, steering_window=0.02, grid_step=0.05,
                       q=np.diag(test_nmpc.Q).tolist(), r=[0.1], terminal_weight="lqr", **kw)
    nominal = test_nmpc.plant_step

    def offset_plant(p, h, sub=10):
        F = nominal(p, h, sub)
        x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 1)
        return ca.Function("offset_plant", [x, u], F(x, u + d))

    test_nmpc.plant_step = offset_plant
    try:
        _, X, _ = test_nmpc.closed_loop(c, PendulumParams(), [0, 0.1, -0.05, 0, 0, 0], stop_time)
    finally:
        test_nmpc.plant_step = nominal
    return X[-1], c


def test_nmpc_observer_removes_the_offset_of_a_constant_force():
    from cosim.models.pendulum import linearize

    d = 2.0
    x, c = _nmpc_with_force_offset(d, 8.0)
    assert abs(x[0]) > 0.3 and "d_hat[0]" not in c.outputs     # the plain NMPC's cart offset
    x, c = _nmpc_with_force_offset(d, 8.0, disturbance_observer=True)
    assert np.abs(x).max() < 1e-3 and c.metrics()["solver_failures"] == 0
    _, B = linearize()        # the force enters the rate rows through D^-1: B[3:6] d
    np.testing.assert_allclose([c.outputs[f"d_hat[{j}]"] for j in range(3)], B[3:, 0] * d,
                               rtol=1e-3)
    x, c = _nmpc_with_force_offset(d, 8.0, disturbance_observer=True, disturbance_states=["force"])
    assert np.abs(x).max() < 1e-3 and c.outputs["d_hat[0]"] == pytest.approx(d, rel=1e-3)


def test_nmpc_observer_runs_with_the_defect_network():
    """The network trains on what d_hat leaves; together they stay offset-free."""
    x, c = _nmpc_with_force_offset(
        2.0, 8.0, disturbance_observer=True, adaptive=True, defect_states=["v", "omega1", "omega2"],
        defect_learning_rate=0.2, defect_output_scale=[1.0, 1.0, 1.0], defect_iterations=5,
        training_windows=25)
    m = c.metrics()
    assert np.abs(x).max() < 1e-3 and m["solver_failures"] == 0
    assert np.isfinite(m["training_loss_last"])


def test_nmpc_observer_settings_errors_one_line():
    from cosim.controllers.mpc.controller import NMPCController

    for kw, msg in ((dict(measured_states=["x"]), "measured_states is for the lqr controller only"),
                    (dict(disturbance_states=["nope"]), "unknown disturbance state"),
                    (dict(disturbance_states=["x", "theta1", "theta2", "v", "omega1", "omega2",
                                              "force"]),
                     "7 disturbances need at least 7 measured states, got 6")):
        with pytest.raises(ValueError, match=msg) as exc:
            c = NMPCController("ctrl", disturbance_observer=True, **kw)
            c.setup(0.0)
        assert "\n" not in str(exc.value)
    from cosim.controllers.mpc.parts import StateMeasurement
    from cosim.models.pendulum import STATE_NAMES

    with pytest.raises(ValueError, match="disturbance_observer needs the default reference and "
                       "measurement"):       # an application's pieces (e.g. nmpc_turbine)
        NMPCController("ctrl", disturbance_observer=True,
                       measurement=StateMeasurement(STATE_NAMES, ()))


def _mujoco_cost(tmp_path, name, *sets):
    from cosim.run.scenario_runner import run_scenario

    out = tmp_path / name
    run_scenario(SCENARIOS / "pendulum_mujoco_nmpc_adaptive.toml", out, plots=False,
                 overrides=list(sets))
    m = json.loads((out / "metrics.json").read_text())
    return m["regulation_cost"], m["ctrl"]["solver_failures"]


@pytest.mark.slow
def test_mujoco_adaptive_nmpc_with_observer_beats_the_observer_alone(tmp_path, adaptive="true"):
    """MuJoCo pendulum (springs, dampers, armature, cart friction), 5 s: NMPC + observer with the
    defect network against NMPC + observer with learning off, same start and seed (measured
    25.4 against 100.2; benchmarks/observer_baselines.py).  ``adaptive = "false"`` in both runs
    makes this fail (the learning-off check)."""
    obs = "components.ctrl.parameters.disturbance_observer=true"
    learned = _mujoco_cost(tmp_path, "learned", obs, f"components.ctrl.parameters.adaptive={adaptive}")
    off = _mujoco_cost(tmp_path, "off", obs, "components.ctrl.parameters.adaptive=false")
    assert learned[1] == 0 and off[1] == 0
    assert learned[0] < 0.5 * off[0]
