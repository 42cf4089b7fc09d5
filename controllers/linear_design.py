"""The linear pieces every model-based controller designs on: the jacobians of a reduced model at a
reference point (CasADi) and their zero-order-hold discretisation (scipy's matrix exponential)."""
from __future__ import annotations

import casadi as ca
import numpy as np


def linearization(model, x_ref, u_ref, w_ref=None) -> tuple[np.ndarray, np.ndarray]:
    """A = df/dx (nx x nx), B = df/du (nx x nu) of ``model.f`` at the reference."""
    x = ca.SX.sym("x", model.nx)
    u = ca.SX.sym("u", model.nu)
    w = ca.SX.sym("w", model.nw)
    f = model.f(x, u, w)
    jac = ca.Function("lqr_jacobians", [x, u, w], [ca.jacobian(f, x), ca.jacobian(f, u)])
    w_ref = np.zeros(model.nw) if w_ref is None else np.asarray(w_ref, float).reshape(-1)
    A, B = jac(np.asarray(x_ref, float).reshape(-1), np.asarray(u_ref, float).reshape(-1), w_ref)
    return np.array(A), np.array(B)


def zoh_discretize(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Zero-order-hold discretisation (Ad, Bd) of xdot = A x + B u for the sample time dt (s)."""
    from scipy.linalg import expm

    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A
    M[:nx, nx:] = B
    E = expm(M * dt)
    return E[:nx, :nx], E[:nx, nx:]
