"""The reference LQR of the neural control window, consistent with the window's own sampling.

The window (``cosim.controllers.neural_window``) holds the control over each grid step h and
advances the model by RK4, so the reference law u = u* - K (x - x*) acts on a sampled-data loop.
The paper's reference is the continuous LQR (CARE).  Its fastest closed-loop poles can lie far
beyond what a grid of h resolves: then the sampled loop x_{k+1} = (Ad - Bd K) x_k (zero-order
hold of the linearisation) is unstable and the window's forward sweep diverges at once (a
double pendulum with h = 0.02 s: pole -146 1/s, |lambda| h = 2.9).  ``reference_lqr`` keeps the
continuous design where its sampled loop is stable (spectral radius below 1) and otherwise takes
the discrete LQR of the zero-order-hold model at h (python-control ``dlqr``; its Riccati matrix
times h, the cost-to-go of the window's cost sum_k h (x'Qx + u'Ru)), which is stable by
construction.  Where the sampled loop is stable but far from the sampled optimum (its quadratic
cost-to-go more than ``AUTO_TOLERANCE`` times the discrete LQR's in some direction: the largest
generalised eigenvalue of (P_c, S_d), P_c from the discrete Lyapunov equation of the loop), the
discrete design is taken as well.  ``design``: "auto" (that rule), "continuous" (always the CARE
design, the paper), "discrete" (always the sampled design).
"""
from __future__ import annotations

import numpy as np

from cosim.controllers.lqr import linearization, lqr, zoh_discretize

#: "auto" keeps the continuous design while its sampled cost-to-go is within this factor of the
#: sampled optimum in every direction (the bundled pendulum at 0.02 s: 1.06)
AUTO_TOLERANCE = 1.25


def _sampled(model, x_ref, u_ref, w_ref, h: float):
    """(A, B) of the model's linearisation at the reference and their zero-order hold (Ad, Bd)."""
    A, B = linearization(model, x_ref, u_ref, w_ref)
    return A, B, *zoh_discretize(A, B, h)


def sampled_spectral_radius(model, K: np.ndarray, x_ref, u_ref, w_ref, h: float) -> float:
    """Spectral radius of Ad - Bd K, (Ad, Bd) the zero-order hold of the model's linearisation at
    the reference for the step h (s)."""
    _, _, Ad, Bd = _sampled(model, x_ref, u_ref, w_ref, h)
    return float(np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K))))


def _cost_ratio(Ad, Bd, K, Q, R, Sd) -> float:
    """Largest ratio, over initial states, of the sampled loop's cost sum (x'Qx + u'Ru) under
    u = -K x to the optimum x'Sd x (inf for an unstable loop)."""
    from scipy.linalg import eigvals, solve_discrete_lyapunov

    closed = Ad - Bd @ K
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        return float("inf")
    P = solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)
    return float(np.max(np.real(eigvals(P, Sd))))


def sampled_cost_ratio(model, K: np.ndarray, Q, R, x_ref, u_ref, w_ref, h: float) -> float:
    """``_cost_ratio`` of the gain K on the model's sampled linearisation (discrete LQR optimum
    of the same Q, R)."""
    A, B, Ad, Bd = _sampled(model, x_ref, u_ref, w_ref, h)
    Q, R = np.asarray(Q, float), np.asarray(R, float)
    _, Sd = lqr(A, B, Q, R, dt=h)
    return _cost_ratio(Ad, Bd, K, Q, R, Sd)


def reference_lqr(model, Q, R, x_ref, u_ref, w_ref, h: float,
                  design: str = "auto") -> tuple[np.ndarray, np.ndarray, str]:
    """(K (nu x nx), S (nx x nx), "continuous" or "discrete"): the reference LQR of the window on
    the grid step h (s); see the module docstring.  Q, R: full weight matrices.  The model is
    linearised once; both designs come from python-control on that one (A, B)."""
    if design not in ("auto", "continuous", "discrete"):
        raise ValueError(f"reference_design must be auto, continuous or discrete, got {design!r}")
    Q, R = np.asarray(Q, float), np.asarray(R, float)
    A, B, Ad, Bd = _sampled(model, x_ref, u_ref, w_ref, h)
    try:
        if design != "discrete":
            K, S = lqr(A, B, Q, R)
            if design == "continuous":
                return K, S, "continuous"
        Kd, Sd = lqr(A, B, Q, R, dt=h)
    except ValueError as exc:
        raise ValueError(f"LQR for model '{model.name}' failed: {exc}") from exc
    if design == "auto" and _cost_ratio(Ad, Bd, K, Q, R, Sd) <= AUTO_TOLERANCE:
        return K, S, "continuous"
    return Kd, Sd * h, "discrete"
