"""Compiled training of the neural controller's defect network (Bottasso et al. 2006, Eqs. 6-8):
one CasADi Function per controller, called every control step (``NeuralController``)."""
from __future__ import annotations

import casadi as ca
import numpy as np


def defect_trainer(defect, model, n_samples: int, iterations: int = 1,
                   clip: float | None = 10.0) -> ca.Function:
    """Compiled steepest-descent training of a bound ``DefectNetwork`` (Eqs. 6-8), one call.

    Function (p_m, X [nx x M], Xdot [nx x M], U [nu x M], W [nw x M], mask [1 x M], eta_m)
    -> (p_m_new, E): targets T_j = Xdot_j[D] - f(X_j, U_j, W_j)[D], error
    E = sum_j mask_j ||(T_j - d(i_j; p_m)) / s_out||^2 / max(1, sum mask) (E before the step),
    ``iterations`` steps p_m <- p_m - eta_m dE/dp_m with the gradient norm clipped to ``clip``
    (the DefectNetwork's own rule); a non-finite gradient leaves p_m unchanged."""
    nx, nu, nw, M = model.nx, model.nu, model.nw, int(n_samples)
    x, xd = ca.SX.sym("x", nx), ca.SX.sym("xdot", nx)
    u, w = ca.SX.sym("u", nu), ca.SX.sym("w", nw)
    p = ca.SX.sym("p_m", defect.n_params)
    D = list(defect.defect_idx)
    target = xd[D] - model.f(x, u, w)[D]
    err = ca.sumsqr((target - defect.defect(xd, x, u, p)) / ca.DM(defect.output_scale))
    sample_err = ca.Function("defect_sample_error", [p, x, xd, u, w], [err])
    P = ca.MX.sym("p_m", defect.n_params)
    X, XD = ca.MX.sym("X", nx, M), ca.MX.sym("Xdot", nx, M)
    U, W = ca.MX.sym("U", nu, M), ca.MX.sym("W", nw, M)
    mask, eta = ca.MX.sym("mask", 1, M), ca.MX.sym("eta_m")
    pm = ca.MX.sym("p", defect.n_params)
    errs = sample_err.map(M)(pm, X, XD, U, W)
    E = ca.dot(mask, errs) / ca.fmax(1, ca.sum2(mask))
    loss = ca.Function("defect_loss", [pm, X, XD, U, W, mask], [E, ca.gradient(E, pm)])
    p_it, E0 = P, None
    for _ in range(max(1, int(iterations))):
        Ei, g = loss(p_it, X, XD, U, W, mask)
        E0 = Ei if E0 is None else E0
        if clip is not None:
            g = g * ca.fmin(1, clip / (ca.norm_2(g) + 1e-300))
        ok = ca.logic_and(Ei < np.inf, ca.norm_2(g) < np.inf)  # False for nan too
        p_it = ca.if_else(ok, p_it - eta * g, p_it)
    return ca.Function("defect_train", [P, X, XD, U, W, mask, eta], [p_it, E0],
                       ["p_m", "X", "Xdot", "U", "W", "mask", "eta_m"], ["p_m_new", "E"])
