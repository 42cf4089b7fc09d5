"""The validation gate on the adaptive defect network (cosim.controllers.mpc.network_gate, the
NMPC's ``gate_windows`` / ``gate_ratio``): its gain against a hand computation, the gated
parameters against the network's own output, a gated-off controller against learning off, the
gain the controller flies with against a recomputation from its own logged errors, and bad
settings."""
import numpy as np
import pytest

from cosim.controllers.defect_network import DefectNetwork
from cosim.controllers.mpc.controller import NMPCController
from cosim.controllers.mpc.network_gate import NetworkGate, gate_gain, gated_params
from cosim.models.pendulum import STATE_NAMES, PendulumParams
from tests.controllers.test_nmpc import closed_loop, scenario_parameters


def test_gain_follows_the_hand_computation():
    g = NetworkGate(3, [0.5, 0.9])
    # fewer than N windows: closed
    assert g.update(1.0, 1.0) == 0.0 and g.update(0.5, 1.0) == 0.0
    # windows (1, 1), (0.5, 1), (0.2, 1): rho = sqrt((1 + 0.25 + 0.04) / 3) = 0.65574,
    # g = (0.9 - 0.65574) / 0.4 = 0.61065
    assert g.update(0.2, 1.0) == pytest.approx(0.61065, abs=1e-5)
    assert g.ratio == pytest.approx(0.65574, abs=1e-5)
    # (0.5, 1), (0.2, 1), (0.1, 2): rho = sqrt(0.30 / 6) = 0.22361 <= 0.5: full
    assert g.update(0.1, 2.0) == 1.0
    # a window without a valid prediction changes nothing
    assert g.update(np.nan, 1.0) == 1.0 and len(g._e_net) == 3
    # (0.2, 1), (0.1, 2), (3, 1): rho = sqrt(9.05 / 6) = 1.2281 >= 0.9: off
    assert g.update(3.0, 1.0) == 0.0 and g.ratio == pytest.approx(1.2281, abs=1e-4)
    # the hard switch: one number r, g = 1 iff rho < r
    assert gate_gain(0.79, 0.8, 0.8) == 1.0 and gate_gain(0.8, 0.8, 0.8) == 0.0
    h = NetworkGate(1, 0.8)
    assert h.update(0.7, 1.0) == 1.0 and h.update(0.9, 1.0) == 0.0
    g.reset()
    assert g.gain == 0.0 and not g._e_net


def test_gated_parameters_scale_the_network_output():
    net = DefectNetwork(5, 2, hidden=4, seed=3, output_scale=[2.0, 0.5])
    rng = np.random.default_rng(0)
    net.params = rng.normal(size=net.n_params)
    I = rng.normal(size=(7, 5))
    d = net.predict(I)
    for gain in (0.0, 0.3, 1.0):
        np.testing.assert_allclose(net.predict(I, gated_params(net, net.params, gain)),
                                   gain * d, rtol=1e-12, atol=1e-14)
    assert not np.any(net.predict(I, gated_params(net, net.params, 0.0)))


def _pendulum(**extra):
    sc, params = scenario_parameters()
    plant = PendulumParams(**{k: v for k, v in sc["components"]["plant"]["parameters"].items()
                              if not k.endswith("_0")})
    x0 = [sc["components"]["plant"]["parameters"].get(f"{s}_0", 0.0) for s in STATE_NAMES]
    return plant, x0, {**params, **extra}


def test_gated_off_controller_flies_the_learning_off_closed_loop():
    """A gate that never opens (hard switch at 1e-9): the NLP gets a zero output layer, i.e. the
    reference model, so the closed loop is learning off's to solver tolerance, while the
    network still trains and its own prediction is still evaluated every window."""
    plant, x0, params = _pendulum(solver="ipopt", max_iter=200,
                                  solver_options={"ipopt": {"tol": 1e-10, "acceptable_iter": 0}})
    runs = {}
    for adaptive in (False, True):
        c = NMPCController("ctrl", **{**params, "adaptive": adaptive, "gate_windows": 5,
                                      "gate_ratio": 1e-9})
        runs[adaptive] = (closed_loop(c, plant, x0, 0.6), c)
    (J0, X0, U0), off = runs[False]
    (J1, X1, U1), on = runs[True]
    assert off.gate is None and on.gate is not None        # the gate acts on the adaptive variant
    np.testing.assert_allclose(U1, U0, rtol=0, atol=1e-6)
    assert np.abs(X1 - X0).max() < 1e-8
    W = on.net.params[:on.net.hidden * on.net.n_outputs]
    assert np.abs(W).max() > 1e-3                          # it trained
    assert not np.any(on.p_m[:W.size])                     # ... but the NLP never saw it
    log = np.array(on.gate_log)
    assert len(log) == on.metrics()["n_solves"] - 1 and np.all(log[:, 3] == 0.0)
    # the network's own prediction is computed, and it is the better one on this plant
    m = on.metrics()
    assert m["prediction_error_network_last"] < 0.8 * m["prediction_error_untrained_last"]
    assert m["prediction_error_last"] == pytest.approx(m["prediction_error_untrained_last"],
                                                       rel=1e-12)
    assert m["gate_gain_mean"] == 0.0 and m["gate_open_fraction"] == 0.0


def test_controller_flies_the_gain_of_its_own_logged_errors():
    """Prequential: the gain of window k is g(rho) of windows k - N .. k - 1, each window's
    network error made with the parameters from before it trained on it; the model used
    (``windows_log`` column 1) is the network at g = 1 and the reference model at g = 0."""
    plant, x0, params = _pendulum()
    N, r = 10, (0.6, 0.9)
    c = NMPCController("ctrl", **{**params, "adaptive": True, "gate_windows": N,
                                  "gate_ratio": list(r)})
    closed_loop(c, plant, x0, 1.5)
    log = np.array(c.gate_log)
    e_net, e0, used = log[:, 1], log[:, 2], log[:, 3]
    want = np.zeros(len(log))
    for k in range(N, len(log)):
        rho = np.sqrt(np.sum(e_net[k - N:k] ** 2) / np.sum(e0[k - N:k] ** 2))
        want[k] = np.clip((r[1] - rho) / (r[1] - r[0]), 0, 1)
    np.testing.assert_allclose(used, want, rtol=0, atol=1e-12)
    assert used[-1] == 1.0 and 0 < c.metrics()["gate_open_fraction"] < 1
    wl = np.array(c.windows_log)
    full, zero = used == 1.0, used == 0.0
    np.testing.assert_allclose(wl[full, 1], e_net[full], rtol=1e-12)
    np.testing.assert_allclose(wl[zero, 1], wl[zero, 2], rtol=1e-12)
    part = ~full & ~zero
    assert part.any() and np.all(np.abs(wl[part, 1] - e_net[part]) > 0)


@pytest.mark.parametrize("key, value, match", [
    ("gate_windows", -1, "gate_windows"),
    ("gate_windows", 2.5, "gate_windows"),
    ("gate_ratio", [0.9, 0.7], "0 < r_full <= r_zero"),
    ("gate_ratio", 0.0, "0 < r_full <= r_zero"),
    ("gate_ratio", [0.5, 0.6, 0.7], r"\[r_full, r_zero\]"),
    ("gate_ratio", "high", "gate_ratio"),
    ("gate_test", "vote", "gate_test"),
    ("gate_bias_t", [6.0, 4.0], "t_zero < t_full"),
])
def test_bad_gate_settings_are_one_error_line(key, value, match):
    kw = {"gate_windows": 10, key: value}
    with pytest.raises(ValueError, match=match) as e:
        NMPCController("ctrl", adaptive=True, **kw)
    assert "\n" not in str(e.value)


def test_turbine_nmpc_names_the_component():
    from cosim.controllers.turbine.nmpc import TurbineNMPC

    with pytest.raises(ValueError, match=r"component 'ctrl': gate_ratio needs") as e:
        TurbineNMPC("ctrl", adaptive=True, gate_windows=50, gate_ratio=[0.85, 0.7])
    assert "\n" not in str(e.value)


def test_bias_test_is_students_t_of_the_reference_residual_on_the_defect_rows():
    """gate_test = "bias": the gate's figure is scipy's one-sample t statistic (zero mean) of
    the reference model's signed errors over the last N windows, on the defect rows only; a
    sustained offset opens the gate, zero-mean noise keeps it shut."""
    from scipy import stats

    rng = np.random.default_rng(3)
    gate = NetworkGate(25, 0.8, test="bias", bias_t=[4.0, 6.0], rows=[1])
    noise = rng.normal(0.0, 1.0, size=(60, 3))
    for k, e in enumerate(noise):
        g = gate.update(1.0, 1.0, e)          # the RMS figures play no part in this test
        if k >= 24:
            window = noise[k - 24:k + 1, 1]
            assert gate.ratio == pytest.approx(abs(stats.ttest_1samp(window, 0.0).statistic))
    assert g == 0.0
    biased = noise + np.array([0.0, 1.5, 0.0])   # the defect row carries a lasting offset
    gains = [gate.update(1.0, 1.0, e) for e in biased]
    assert gains[-1] == 1.0
    other = NetworkGate(25, 0.8, test="bias", rows=[0])  # the same offset on a row not learnt
    assert max(other.update(1.0, 1.0, e) for e in biased) == 0.0
    t = gate.ratio
    mid = NetworkGate(2, 0.8, test="bias", bias_t=[t - 1.0, t + 1.0])
    for e in biased[-2:, 1:2]:
        mid.update(1.0, 1.0, e)
    assert mid.gain == pytest.approx(np.clip((mid.ratio - (t - 1.0)) / 2.0, 0, 1))

