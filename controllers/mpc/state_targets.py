"""Defect-network training samples from the measured states alone (``defect_targets = "states"``).

The paper trains the defect network on measured state rates: T = xdot_meas - f(x, u) (Eq. 6),
so the plant must output its accelerations (``der_<state>``), which a user's FMU rarely does and
which the non-learning controllers it is compared with do not read.  With ``"states"`` the
controller makes the samples from two consecutive measured states instead, through the
reference model's one-step prediction over the communication step h (s):

    x_hat_k  = Phi_ref(x_{k-1}, u_{k-1}, w; h)          (RK4, the NMPC's own predictor)
    x_mid    = (x_{k-1} + x_k) / 2                       (the transcription's mid-point)
    xdot_eq  = f_ref(x_mid, u_{k-1}, w) + (x_k - x_hat_k) / h

so that the network's target T = xdot_eq - f_ref(x_mid, u, w) = (x_k - x_hat_k) / h is the
one-step prediction error per unit time: for a defect d that is smooth over the step, the
velocity rows' error is h d + O(h^2) and the target is d at the step's mid-point to O(h).
Nothing but the states (and the disturbances the model reads) is measured; the defect rows of
the position states (whose true rate is a velocity state) get O(h) targets and are normally not
among ``defect_states``.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

#: (x0 (nx,), u (nu,), w (nw,), h) -> x after one step of h with the reference model (nx,)
OneStep = Callable[[np.ndarray, np.ndarray, np.ndarray, float], np.ndarray]
#: (x (nx,), u (nu,), w (nw,)) -> f_ref(x, u, w) (nx,)
Rates = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


class StateDifferenceSamples:
    """Turns consecutive measured states into (x_mid, xdot_eq) training pairs (module doc).

    one_step: the reference model's one-step map; rates: its right-hand side f_ref.
    """

    def __init__(self, one_step: OneStep, rates: Rates):
        self.one_step, self.rates = one_step, rates
        self.x_prev: np.ndarray | None = None

    def reset(self) -> None:
        self.x_prev = None

    def observe(self, x: np.ndarray) -> None:
        """Remember the state measured at the current sample (nx,)."""
        self.x_prev = np.array(x, float, copy=True)

    def sample(self, x: np.ndarray, u: np.ndarray, w: np.ndarray, h: float):
        """(x_mid, xdot_eq) for the step of h (s) that ended at state x under the held command u,
        or None before a previous state was observed; x becomes the previous state."""
        x = np.asarray(x, float)
        prev, self.x_prev = self.x_prev, x.copy()
        if prev is None or not h > 0:
            return None
        x_hat = np.asarray(self.one_step(prev, u, w, h), float).reshape(-1)
        x_mid = 0.5 * (prev + x)
        xdot = np.asarray(self.rates(x_mid, u, w), float).reshape(-1) + (x - x_hat) / h
        return x_mid, xdot
