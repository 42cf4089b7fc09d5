"""A linear model about an operating point, and the ``ReducedModel`` it defines.

``LinearModel`` holds  xdot = f0 + A (x - x0) + B (u - u0)  (A: nx x nx, B: nx x nu, f0, x0:
nx, u0: nu, in the model's units) with the names of its states and inputs and the name of the
method that derived it.  ``linear_reduced_model(lin, ...)`` turns it into a ``ReducedModel``
whose ``f`` is that expression as a CasADi Function (no disturbances), the model the LQR, NMPC
and neural controllers use and the reference model the defect network augments.
"""
from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from cosim.models.reduced import ReducedModel

#: typical magnitude of a state by unit (the default x_scale where the FMU declares no nominal)
UNIT_SCALES = {"rad": 0.2, "rad/s": 1.0, "m": 0.5, "m/s": 1.0}


@dataclass
class LinearModel:
    """xdot = f0 + A (x - x0) + B (u - u0); ``method`` names the derivation, ``info`` holds its
    details (step sizes, fit residuals)."""

    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    f0: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    method: str
    info: dict = field(default_factory=dict)
    #: dt (s) -> (Ad, Bd), the plant's own discrete map over a sample time, where the derivation
    #: has one (a wrapped MuJoCo FMU: ``cosim.models.mujoco_linearization``), else None
    sampled: Callable[[float], tuple[np.ndarray, np.ndarray] | None] | None = None

    def __post_init__(self):
        nx, nu = len(self.state_names), len(self.input_names)
        self.A = np.asarray(self.A, float).reshape(nx, nx)
        self.B = np.asarray(self.B, float).reshape(nx, nu)
        for name, n in (("f0", nx), ("x0", nx), ("u0", nu)):
            setattr(self, name, np.asarray(getattr(self, name), float).reshape(n))


def linear_function(lin: LinearModel, name: str = "linear_f") -> ca.Function:
    """CasADi Function (x[nx], u[nu], w[0]) -> f0 + A (x - x0) + B (u - u0)."""
    nx, nu = lin.A.shape[0], lin.B.shape[1]
    x, u, w = ca.SX.sym("x", nx), ca.SX.sym("u", nu), ca.SX.sym("w", 0)
    xdot = ca.DM(lin.f0) + ca.mtimes(ca.DM(lin.A), x - ca.DM(lin.x0)) \
        + ca.mtimes(ca.DM(lin.B), u - ca.DM(lin.u0))
    return ca.Function(name, [x, u, w], [xdot], ["x", "u", "w"], ["xdot"])


def default_scales(names, units: dict, nominal: dict, lb=None, ub=None) -> np.ndarray:
    """Typical magnitudes: half the range [lb, ub] where both are finite, else the FMU's declared
    ``nominal`` (when not 1, FMI's default), else ``UNIT_SCALES`` by unit, else 1."""
    out = []
    for i, n in enumerate(names):
        lo = -np.inf if lb is None else lb[i]
        hi = np.inf if ub is None else ub[i]
        if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
            out.append(0.5 * (hi - lo))
        elif nominal.get(n) not in (None, 1.0) and nominal[n] > 0:
            out.append(float(nominal[n]))
        else:
            out.append(UNIT_SCALES.get(units.get(n, ""), 1.0))
    return np.array(out, float)


def linear_reduced_model(lin: LinearModel, name: str, *, units: dict | None = None,
                         u_lb=None, u_ub=None, nominal: dict | None = None,
                         x_scale=None, u_scale=None) -> ReducedModel:
    """The ``ReducedModel`` of ``lin``: states and controls named as its states and inputs,
    control bounds u_lb/u_ub (nu, default unbounded), units {name: unit}, scales given or
    ``default_scales``; ``params`` is ``lin`` itself (A, B, the operating point, the method)."""
    units = {k: v for k, v in (units or {}).items() if v}
    nominal = nominal or {}
    nu = len(lin.input_names)
    lb = np.full(nu, -np.inf) if u_lb is None else np.asarray(u_lb, float)
    ub = np.full(nu, np.inf) if u_ub is None else np.asarray(u_ub, float)
    xs = default_scales(lin.state_names, units, nominal) if x_scale is None else x_scale
    us = default_scales(lin.input_names, units, nominal, lb, ub) if u_scale is None else u_scale
    return ReducedModel(
        name=name, state_names=tuple(lin.state_names), control_names=tuple(lin.input_names),
        f=linear_function(lin, re.sub(r"_+", "_", re.sub(r"\W", "_", f"linear_{name}_f"))),
        u_lb=lb, u_ub=ub, x_scale=xs, u_scale=us, params=lin,
        units={n: units[n] for n in (*lin.state_names, *lin.input_names) if n in units})


def central_differences(f, x0: np.ndarray, u0: np.ndarray, step: float = 1e-6):
    """(df/dx, df/du) of f(x, u) -> (nx,) at (x0, u0) by central differences, step
    ``step`` x max(1, |value|) per coordinate."""
    def column(k, z0, call):
        e = step * max(1.0, abs(z0[k]))
        zp, zm = z0.copy(), z0.copy()
        zp[k] += e
        zm[k] -= e
        return (call(zp) - call(zm)) / (2.0 * e)

    A = np.column_stack([column(k, x0, lambda z: f(z, u0)) for k in range(x0.size)])
    B = np.column_stack([column(k, u0, lambda z: f(x0, z)) for k in range(u0.size)]) \
        if u0.size else np.zeros((x0.size, 0))
    return A, B
