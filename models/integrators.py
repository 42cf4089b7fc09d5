"""Fixed-step integrators, written once for every plant FMU, reduced model and controller.

``rk4_step(f, x, h, *args)``: one classical Runge-Kutta step of  xdot = f(x, *args)  with the
arguments held (CasADi or numpy values; ``f`` is any callable, e.g. a CasADi Function).
``rk4_function(f, n_sub, name)``: a CasADi Function ``(x, *args, h) -> x(t + h)`` made of
``n_sub`` equal RK4 sub-steps of ``h / n_sub``, folded into one call (one CasADi call costs
15-20 us from Python, so a communication step's sub-steps belong in one Function).
"""
from __future__ import annotations

from typing import Any, Callable

import casadi as ca


def rk4_step(f: Callable[..., Any], x: Any, h: Any, *args: Any) -> Any:
    """x(t + h) after one classical RK4 step of xdot = f(x, *args), args held over the step."""
    k1 = f(x, *args)
    k2 = f(x + h / 2 * k1, *args)
    k3 = f(x + h / 2 * k2, *args)
    k4 = f(x + h * k3, *args)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_function(f: ca.Function, n_sub: int = 1, name: str = "rk4") -> ca.Function:
    """CasADi Function (x, *args, h) -> x(t + h): ``n_sub`` RK4 sub-steps of h / n_sub.

    f: CasADi Function (x, *args) -> xdot (same shape as x); args are held over the step.
    n_sub: number of equal sub-steps (>= 1).
    """
    if int(n_sub) < 1:
        raise ValueError(f"n_sub must be >= 1, got {n_sub}")
    sym = ca.SX if f.is_a("SXFunction") else ca.MX  # an SX f is inlined into the sub-step
    x = sym.sym("x", f.size1_in(0), f.size2_in(0))
    args = [sym.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(1, f.n_in())]
    h = sym.sym("h")
    step = ca.Function(f"{name}_sub", [x, *args, h], [rk4_step(f, x, h, *args)])
    if int(n_sub) == 1:
        return ca.Function(name, [x, *args, h], [step(x, *args, h)])
    X = ca.MX.sym("x", f.size1_in(0), f.size2_in(0))
    A = [ca.MX.sym(f.name_in(i), f.size1_in(i), f.size2_in(i)) for i in range(1, f.n_in())]
    H = ca.MX.sym("h")
    acc = step.mapaccum(f"{name}_acc", int(n_sub))  # accumulates x; args repeated per sub-step
    xs = acc(X, *[ca.repmat(a, 1, int(n_sub)) for a in A], ca.repmat(H / n_sub, 1, int(n_sub)))
    return ca.Function(name, [X, *A, H], [xs[:, -1]])
