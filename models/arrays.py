"""Settings given as lists in a scenario, turned into checked numpy arrays (one place for all
controllers and ReducedModel): weight matrices, vectors of a stated length and reference
trajectories."""
from __future__ import annotations

import numpy as np


def weight_matrix(v, n: int, name: str) -> np.ndarray:
    """(n, n) weight from None (identity), a scalar (times identity), a diagonal list (n,) or a
    full matrix (n, n); ValueError naming the setting otherwise."""
    if v is None:
        return np.eye(n)
    a = np.asarray(v, dtype=float)
    if a.ndim <= 1:
        a = a.reshape(-1)
        if a.size == 1 and n != 1:
            a = np.full(n, a[0])
        if a.size != n:
            raise ValueError(f"{name}: expected {n} diagonal entries, got {a.size}")
        return np.diag(a)
    if a.shape != (n, n):
        raise ValueError(f"{name}: expected shape ({n}, {n}), got {a.shape}")
    return a


def vector(v, n: int, name: str, default=None) -> np.ndarray:
    """(n,) vector from a list of n values or a scalar (repeated); None gives ``default`` (a
    scalar repeated or n values; a ValueError when there is no default)."""
    if v is None:
        if default is None:
            raise ValueError(f"{name} is required ({n} values)")
        return np.broadcast_to(np.asarray(default, dtype=float), (n,)).copy()
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.size == 1 and n != 1:
        a = np.full(n, a[0])
    if a.size != n:
        raise ValueError(f"{name}: expected {n} values, got {a.size}")
    return a


def trajectory(v, rows: int, n: int, name: str) -> np.ndarray:
    """(rows, n) from a constant (n,) or a trajectory (rows, n); returned row-major so that
    ravel() matches ca.vec of an (n, rows) matrix.  ValueError naming the setting otherwise."""
    a = np.asarray(v, dtype=float)
    if a.ndim <= 1:
        a = a.reshape(-1)
        if a.size != n:
            raise ValueError(f"{name}: expected {n} values or a ({rows}, {n}) trajectory, "
                             f"got {a.size} values")
        return np.repeat(a[None, :], rows, axis=0)
    if a.shape != (rows, n):
        raise ValueError(f"{name}: expected shape ({rows}, {n}), got {a.shape}")
    return a
