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

    def __init__(self, windows: int, ratio):
        if isinstance(windows, bool) or int(windows) != windows or windows < 1:
            raise ValueError(f"gate_windows must be a positive integer, got {windows!r}")
        self.windows = int(windows)
        self.r_full, self.r_zero = parse_gate_ratio(ratio)
        self.reset()

    def reset(self) -> None:
        self._e_net: deque[float] = deque(maxlen=self.windows)
        self._e_0: deque[float] = deque(maxlen=self.windows)
        self.gain = 0.0
        self.ratio = float("nan")

    def update(self, e_net: float, e_0: float) -> float:
        """Record one window's errors (network, zero network) and return the new gain."""
        if not (np.isfinite(e_net) and np.isfinite(e_0)):
            return self.gain                  # a window without a valid prediction: no change
        self._e_net.append(float(e_net))
        self._e_0.append(float(e_0))
        if len(self._e_net) < self.windows:
            return self.gain
        den = float(np.sum(np.square(self._e_0)))
        num = float(np.sum(np.square(self._e_net)))
        self.ratio = float(np.sqrt(num / den)) if den > 0 else (0.0 if num == 0 else np.inf)
        self.gain = gate_gain(self.ratio, self.r_full, self.r_zero)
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
