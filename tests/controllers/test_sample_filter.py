"""SampleLowpass (cosim.controllers.mpc.sample_filter): the training-sample low-pass of the
defect network, against the closed-form gain of the bilinear Butterworth filter."""
import numpy as np
import pytest

from cosim.controllers.mpc.sample_filter import SampleLowpass

H = 0.05


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("w", [0.2, 0.6, 2.7, 11.0])
def test_sinusoid_gain_is_the_bilinear_butterworth_magnitude(order, w):
    """|H(e^{jwh})| = 1 / sqrt(1 + (tan(w h / 2) / tan(wc h / 2))^(2 n)) (bilinear transform of
    the n-th order Butterworth with its corner pre-warped to wc)."""
    wc = 0.6
    f = SampleLowpass(wc, order)
    t = np.arange(int(400 / H)) * H
    y, = f(np.sin(w * t)[:, None], h=H)
    tail = t > 200                                  # the start-up transient has decayed
    amp = np.sqrt(2 * np.mean(y[tail, 0] ** 2))
    exact = 1 / np.sqrt(1 + (np.tan(w * H / 2) / np.tan(wc * H / 2)) ** (2 * order))
    assert amp == pytest.approx(exact, rel=0.01, abs=1e-4)


def test_windows_chain_into_one_pass_and_keep_a_static_linear_map():
    rng = np.random.default_rng(1)
    I = rng.normal(size=(400, 3)).cumsum(axis=0)
    J = np.array([[1.0, -2.0], [0.5, 0.0], [0.0, 3.0]])
    T = I @ J
    whole = SampleLowpass(1.0)(I, T, h=H)
    f = SampleLowpass(1.0)
    parts = [f(I[k:k + 4], T[k:k + 4], h=H) for k in range(0, 400, 4)]
    for j in range(2):
        np.testing.assert_allclose(np.vstack([p[j] for p in parts]), whole[j], rtol=1e-12,
                                   atol=1e-12)
    np.testing.assert_allclose(whole[1], whole[0] @ J, rtol=1e-9, atol=1e-9)
    # the first sample starts the filter at rest: a constant passes unchanged
    c, = SampleLowpass(1.0)(np.full((50, 1), 3.0), h=H)
    np.testing.assert_allclose(c, 3.0, rtol=1e-12)


def test_bad_settings_are_refused():
    with pytest.raises(ValueError, match="corner"):
        SampleLowpass(0.0)
    with pytest.raises(ValueError, match="Nyquist"):
        SampleLowpass(100.0)(np.zeros((3, 1)), h=H)
    f = SampleLowpass(1.0)
    f(np.zeros((3, 1)), h=H)
    with pytest.raises(ValueError, match="step changed"):
        f(np.zeros((3, 1)), h=0.1)


@pytest.mark.parametrize("wc, order", [(0.5, 2), (2.0, 1), (5.0, 3)])
def test_settled_rows_come_after_the_initial_states_response_decays_to_2_percent(wc, order):
    """The filter's output minus the zero-state response (scipy.signal.dlsim of its
    state-space form, another implementation than lfilter) is the response to the at-rest
    initial state alone; it stays within 2 % of the first sample from settle_samples on and not
    before, and ``settled`` marks exactly those rows, also when fed window by window."""
    from scipy import signal

    rng = np.random.default_rng(3)
    y = 1.0 + 0.3 * rng.normal(size=(600, 1))
    f = SampleLowpass(wc, order)
    parts, masks = [], []
    for k in range(0, 600, 4):
        parts.append(f(y[k:k + 4], h=H)[0])
        masks.append(f.settled)
    out, settled = np.vstack(parts), np.concatenate(masks)
    b, a = signal.butter(order, wc / (2 * np.pi), fs=1 / H)
    _, zero_state, _ = signal.dlsim(signal.StateSpace(*signal.tf2ss(b, a), dt=H), y)
    free = np.abs(out - zero_state)[:, 0] / y[0, 0]
    n = f.settle_samples
    assert 0 < n < 600
    assert free[n:].max() <= 0.02 and free[n - 1] > 0.02
    np.testing.assert_array_equal(settled, np.arange(600) >= n)
