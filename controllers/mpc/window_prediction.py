"""One-window predictions of the NMPC's model (``cosim.controllers.mpc.controller``): the state
after a window flown with the applied controls, by the reference model with or without the
defect network, and the size of the window's true defect.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from cosim.models.integrators import rk4_step


class WindowPredictor:
    """Predictions of ``model`` (a ReducedModel), augmented by ``net`` (a DefectNetwork or None);
    the CasADi functions are built once per number of steps."""

    def __init__(self, model, net=None):
        self.model, self.net = model, net
        self._predictors: dict[int, ca.Function] = {}
        self._f_maps: dict[int, ca.Function] = {}     # the model mapped over n samples

    def predict(self, x0, U, w, h, p_m) -> np.ndarray:
        """State (nx,) after len(U) steps of h (s) from x0 under the controls U (n, nu) and the
        disturbance w, RK4 with 4 sub-steps (cosim.models.integrators); p_m: network parameters
        (None without a network)."""
        n = len(U)
        if n not in self._predictors:
            m = self.model
            xs = ca.SX.sym("x", m.nx); Us = ca.SX.sym("U", m.nu, n)
            ws = ca.SX.sym("w", m.nw)
            ps = ca.SX.sym("p", 0 if self.net is None else self.net.n_params)
            if self.net is None:
                rhs = lambda x_, u_: m.f(x_, u_, ws)  # noqa: E731
            else:
                f = self.net.augment(m)
                rhs = lambda x_, u_: f(x_, u_, ws, ps)  # noqa: E731
            xk = xs
            for j in range(n):
                for _ in range(4):
                    xk = rk4_step(rhs, xk, h / 4, Us[:, j])
            self._predictors[n] = ca.Function("predict", [xs, Us, ws, ps], [xk])
        p = np.zeros(0) if p_m is None else p_m
        return np.array(self._predictors[n](x0, U.T, w, p)).reshape(-1)

    def defect_size(self, window: list, Ts: float) -> float:
        """Ts x RMS of the scaled true defect (xdot - f(x, u, w)) / x_scale over the window's
        samples (x, xdot, u, w), in one call of the mapped model; NaN for an empty window."""
        if not window:
            return float("nan")
        m = self.model
        X, Xd, Uw, W = (np.array(c) for c in zip(*window))
        n = len(X)
        if n not in self._f_maps:
            self._f_maps[n] = m.f.map(n)
        f0 = np.array(self._f_maps[n](X.T, Uw.T, W.T)).T.reshape(n, m.nx)
        d = (Xd - f0) / m.x_scale
        return Ts * float(np.sqrt(np.mean(np.square(d))))
