"""The drive-train notch of the turbine NMPC's measurement filter (cosim.controllers.turbine.
estimation.NotchFilter, ROSCO 2.10.6 Filters.f90 NotchFilter) against scipy.signal: the bilinear
transform of the same analytic H(s) = (s^2 + 2 b_n w s + w^2) / (s^2 + 2 b_d w s + w^2), its
frequency response at the notch and far from it, unit steady-state gain; and the notch in the
TurbineStateEstimator (off by default, attenuating a drive-train oscillation when on)."""
import dataclasses
import math

import numpy as np
import pytest
import scipy.signal as sg

import cosim.models
from cosim.controllers.turbine.estimation import NotchFilter, TurbineStateEstimator
from cosim.controllers.turbine.nmpc import TurbineNMPCSettings, power_controlled_model

W0, BN, BD, H = 10.7, 0.05, 0.25, 0.05      # rad/s, -, -, s (the NMPC's controller step)


def analytic(w0=W0, bn=BN, bd=BD):
    return [1.0, 2.0 * bn * w0, w0 ** 2], [1.0, 2.0 * bd * w0, w0 ** 2]


def run(filt, x):
    return np.array([filt.step(v, H) for v in x])


def amplitude(y, w, t):
    """Amplitude of the component at w (rad/s) of y over whole periods (least squares)."""
    A = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c = np.linalg.lstsq(A, y, rcond=None)[0]
    return math.hypot(c[0], c[1])


def test_coefficients_are_scipys_bilinear_transform():
    b, a = NotchFilter(W0, BN, BD).coefficients(H)
    bs, as_ = sg.bilinear(*analytic(), fs=1.0 / H)
    np.testing.assert_allclose(b, bs, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a, as_, rtol=1e-12, atol=1e-14)


def test_time_response_matches_lfilter_and_starts_at_rest():
    rng = np.random.default_rng(4)
    x = 1.2 + 0.05 * rng.standard_normal(600)
    y = run(NotchFilter(W0, BN, BD), x)
    bs, as_ = sg.bilinear(*analytic(), fs=1.0 / H)
    # at rest at x[0] before the first sample; unit DC gain makes that lfilter on x - x[0]
    ref = sg.lfilter(bs, as_, x - x[0]) + x[0]
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("w", [W0, 0.1 * W0, 0.2 * W0, 4.0 * W0])
def test_frequency_response_at_and_away_from_the_notch(w):
    wd = 2.0 / H * math.atan(W0 * H / 2.0)      # Tustin without pre-warping moves the notch
    w = wd if w == W0 else w
    t = H * np.arange(4000)
    y = run(NotchFilter(W0, BN, BD), np.sin(w * t))
    keep = t > 40.0                              # transient of the 1 / (b_d w0) = 0.37 s poles gone
    gain = amplitude(y[keep], w, t[keep])
    bs, as_ = sg.bilinear(*analytic(), fs=1.0 / H)
    expected = abs(sg.freqz(bs, as_, worN=[w * H])[1][0])
    assert gain == pytest.approx(expected, rel=1e-3)
    if w == wd:                                  # the analytic depth b_n / b_d at the notch
        assert gain == pytest.approx(BN / BD, rel=1e-3)
    else:                                        # continuous |H(jw)| far from it
        num, den = analytic()
        assert gain == pytest.approx(abs(sg.freqs(num, den, worN=[w])[1][0]), rel=0.03)
        assert gain > 0.9


def test_steady_state_gain_is_one():
    f = NotchFilter(W0, 0.0, 0.5)
    y = run(f, np.r_[np.full(10, 1.0), np.full(400, 1.3)])
    assert y[-1] == pytest.approx(1.3, rel=1e-9)
    b, a = f.coefficients(H)
    assert b.sum() / a.sum() == pytest.approx(1.0, rel=1e-12)


@pytest.fixture(scope="module")
def model():
    return power_controlled_model(cosim.models.reduced_model("nrel5mw"))


def estimated_speed(model, settings, omega_of_t):
    est = TurbineStateEstimator(model, lambda: settings, lambda t, v: np.array([v]))
    n = model.params.gear_ratio
    out = []
    for k in range(1200):
        t = H * k
        x, _, _ = est.measure(t, {"gen_speed": n * omega_of_t(t), "pitch": 0.1,
                                  "gen_torque": 43000.0, "tower_top_acc": 0.0},
                              np.array([0.1, 5.0e6]))
        out.append(x[0])
    return H * np.arange(1200), np.array(out)


def test_estimator_notch_off_by_default_and_attenuates_the_mode_when_on(model):
    base = TurbineNMPCSettings()
    assert base.notch_frequency == 0.0
    wd = 2.0 / H * math.atan(W0 * H / 2.0)
    omega = lambda t: 1.2 + 0.02 * math.sin(wd * t) + 0.01 * math.sin(0.5 * t)
    t, off = estimated_speed(model, base, omega)
    _, on = estimated_speed(model, dataclasses.replace(base, notch_frequency=W0,
                                                       notch_beta_num=0.0), omega)
    keep = t > 20.0
    lp = abs(1.0 / (1.0 + 1j * wd / base.speed_corner))          # the 10 rad/s low-pass alone
    assert amplitude(off[keep], wd, t[keep]) == pytest.approx(0.02 * lp, rel=0.1)
    assert amplitude(on[keep], wd, t[keep]) < 0.01 * 0.02
    # the slow part (0.5 rad/s) passes both
    assert amplitude(on[keep], 0.5, t[keep]) == pytest.approx(
        amplitude(off[keep], 0.5, t[keep]), rel=0.02)
