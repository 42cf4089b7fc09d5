"""Validation gate on the adaptive defect network (prequential, on the controller's own windows).

The NMPC's network is trained on-line; whether its correction makes the one-window prediction
better is measured on data it has not yet been trained on: after each steering window the
network's prediction of that window (its parameters from before it trains on it) and the zero
network's prediction (the reference model alone) are compared with the measured state.  The
gate lets the correction into the NLP only while the network is clearly the better predictor:

    rho = sqrt(sum_k e_net,k^2 / sum_k e_0,k^2)        over the last N windows k
    g   = 1 for rho <= r_full,  0 for rho >= r_zero,  linear in between
          (r_full == r_zero = r: a hard switch, g = 1 iff rho < r);   g = 0 before N windows

e_net, e_0: RMS of the scaled end-of-window errors (x_pred - x_meas) / x_scale (dimensionless).
The gated parameters scale the network's output layer (W, b of ``DefectNetwork``) by g, so the
defect the NLP sees is g x the network's output (before ``defect_bound``, if set; with g = 0 the
augmented model is exactly the reference model).  The network keeps training whatever g is.

Settings (``NMPCSettings``): ``gate_windows`` N (0: off, the default) and ``gate_ratio``
([r_full, r_zero] or one number r).

``gate_test = "bias"`` asks another question: is the reference model's error systematic?  Over
the last N windows, per defect row i, the signed scaled end-of-window errors e_0,k,i of the
reference model alone give

    t_i = |mean_k e_0,k,i| / (std_k e_0,k,i / sqrt(N))        (Student's t of a zero mean)
    g   = 0 for max_i t_i <= t_zero, 1 for >= t_full, linear in between   (``gate_bias_t``)

A sustained one-signed residual (a gust's ramp, a lasting defect) opens the gate; zero-mean
residuals (turbulence, noise) keep it shut, whatever the network predicts.
"""
from __future__ import annotations

from collections import deque

import numpy as np


def parse_gate_ratio(value) -> tuple[float, float]:
    """(r_full, r_zero) from ``gate_ratio``: one number r (a hard switch) or two numbers
    0 < r_full <= r_zero.  ValueError (one line) otherwise."""
    vals = [value] if isinstance(value, (int, float)) and not isinstance(value, bool) else value
    try:
        r = [float(v) for v in vals]
    except (TypeError, ValueError):
        raise ValueError(f"gate_ratio must be a number or [r_full, r_zero], got {value!r}") from None
    if len(r) == 1:
        r = r * 2
    if len(r) != 2 or not all(np.isfinite(r)):
        raise ValueError(f"gate_ratio must be a number or [r_full, r_zero], got {value!r}")
    if r[0] <= 0 or r[1] < r[0]:
        raise ValueError(f"gate_ratio needs 0 < r_full <= r_zero, got {value!r}")
    return r[0], r[1]


class NetworkGate:
    """The gain g in [0, 1] on the defect network's correction; see the module docstring.

    windows: N >= 1 (last windows in the ratio).  ratio: ``gate_ratio`` (see parse_gate_ratio).
    """

    def __init__(self, windows: int, ratio, test: str = "prediction", bias_t=(4.0, 6.0),
                 rows=None):
        if isinstance(windows, bool) or int(windows) != windows or windows < 1:
            raise ValueError(f"gate_windows must be a positive integer, got {windows!r}")
        if test not in ("prediction", "bias"):
            raise ValueError(f"gate_test must be 'prediction' or 'bias', got {test!r}")
        self.windows = int(windows)
        self.r_full, self.r_zero = parse_gate_ratio(ratio)
        self.test, self.rows = test, None if rows is None else list(rows)
        t = [float(v) for v in bias_t]
        if len(t) != 2 or not 0 <= t[0] < t[1]:
            raise ValueError(f"gate_bias_t needs [t_zero, t_full] with 0 <= t_zero < t_full, "
                             f"got {bias_t!r}")
        self.t_zero, self.t_full = t
        self.reset()

    def reset(self) -> None:
        self._e_net: deque[float] = deque(maxlen=self.windows)
        self._e_0: deque[float] = deque(maxlen=self.windows)
        self._signed: deque[np.ndarray] = deque(maxlen=self.windows)
        self.gain = 0.0
        self.ratio = float("nan")

    def update(self, e_net: float, e_0: float, e_0_signed=None) -> float:
        """Record one window's errors (network, zero network: RMS; the zero network's signed
        scaled errors per state for ``test = "bias"``) and return the new gain."""
        if not (np.isfinite(e_net) and np.isfinite(e_0)):
            return self.gain                  # a window without a valid prediction: no change
        if self.test == "bias":
            return self._update_bias(e_0_signed)
        self._e_net.append(float(e_net))
        self._e_0.append(float(e_0))
        if len(self._e_net) < self.windows:
            return self.gain
        den = float(np.sum(np.square(self._e_0)))
        num = float(np.sum(np.square(self._e_net)))
        self.ratio = float(np.sqrt(num / den)) if den > 0 else (0.0 if num == 0 else np.inf)
        self.gain = gate_gain(self.ratio, self.r_full, self.r_zero)
        return self.gain

    def _update_bias(self, e_0_signed) -> float:
        """``test = 'bias'``: the gain from the t statistic of the zero network's signed errors
        on the defect rows over the last N windows (module docstring)."""
        e = np.asarray(e_0_signed, float).ravel()
        if self.rows is not None:
            e = e[self.rows]
        if not np.all(np.isfinite(e)):
            return self.gain
        self._signed.append(e)
        if len(self._signed) < max(self.windows, 2):
            return self.gain
        E = np.array(self._signed)
        se = E.std(axis=0, ddof=1) / np.sqrt(len(E))
        t = np.where(se > 0, np.abs(E.mean(axis=0)) / np.where(se > 0, se, 1.0), 0.0)
        self.ratio = float(np.max(t))         # the t statistic, logged as the gate's figure
        self.gain = float(np.clip((self.ratio - self.t_zero) / (self.t_full - self.t_zero), 0, 1))
        return self.gain


def gate_gain(rho: float, r_full: float, r_zero: float) -> float:
    """g(rho): 1 at or below r_full, 0 at or above r_zero, linear between; for
    r_full == r_zero a hard switch (1 iff rho < r)."""
    if r_zero == r_full:
        return 1.0 if rho < r_full else 0.0
    return float(np.clip((r_zero - rho) / (r_zero - r_full), 0.0, 1.0))


def gated_params(net, params: np.ndarray, gain: float) -> np.ndarray:
    """``params`` of ``net`` (a DefectNetwork) with its output layer W, L and b scaled by gain."""
    p = np.array(params, float, copy=True)
    if gain == 1.0:
        return p
    nh, ni, no = net.hidden, net.n_inputs, net.n_outputs
    p[:nh * no] *= gain                       # W
    p[nh * no + ni * nh + nh:] *= gain        # L (when linear) and b
    return p
