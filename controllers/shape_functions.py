"""Shape functions phi_k(tau) over a prediction window (Bottasso et al. 2006, Eq. 16).

``shape_matrix(kind, n_nodes, times, window)`` returns Phi (len(times) x n_nodes) with
Phi[i, k] = phi_k(times[i]); the control defect on the window is then v(tau_i) = U @ Phi[i]
for nodal values U (nu x n_nodes).

Kinds:
- ``"hat"``: linear hat (piecewise-linear Lagrange) functions on n_nodes >= 2 equally spaced
  nodes tau_k = k Tp / (n_nodes - 1), k = 0..n_nodes-1; continuous, sum to one, phi_k(tau_j) =
  delta_kj, so v(0) = U[:, 0].
- ``"constant"``: piecewise-constant functions on n_nodes equal sub-intervals [k, k+1) Tp/n_nodes
  (the last one closed at Tp).
"""
from __future__ import annotations

import numpy as np

KINDS = ("hat", "constant")


def shape_matrix(kind: str, n_nodes: int, times, window: float) -> np.ndarray:
    """Phi[i, k] = phi_k(times[i]) for times in [0, window] (s); shape (len(times), n_nodes)."""
    t = np.asarray(times, dtype=float).reshape(-1)
    if window <= 0:
        raise ValueError(f"prediction window must be positive, got {window}")
    if np.any(t < -1e-12) or np.any(t > window * (1 + 1e-12)):
        raise ValueError("shape-function evaluation times must lie in [0, window]")
    if kind == "hat":
        if n_nodes < 2:
            raise ValueError("hat shape functions need n_nodes >= 2")
        nodes = np.linspace(0.0, window, n_nodes)
        spacing = nodes[1] - nodes[0]
        return np.clip(1.0 - np.abs(t[:, None] - nodes[None, :]) / spacing, 0.0, 1.0)
    if kind == "constant":
        if n_nodes < 1:
            raise ValueError("constant shape functions need n_nodes >= 1")
        idx = np.minimum((t / window * n_nodes).astype(int), n_nodes - 1)
        phi = np.zeros((t.size, n_nodes))
        phi[np.arange(t.size), idx] = 1.0
        return phi
    raise ValueError(f"unknown shape-function kind '{kind}'; known: {', '.join(KINDS)}")
