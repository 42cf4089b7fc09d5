"""Polynomial extrapolation of coupling inputs over a Jacobi communication step.

With ``jacobi`` every component steps from t to t + h with its inputs taken at t.  Holding them
constant (order 0, zero-order hold) makes the coupling first order in h; extrapolating each
connected output with the polynomial through its last ``order + 1`` communication points
(order 1: linear through t and the point before, order 2: quadratic through three) makes it
second or third order.  How the polynomial reaches a component:

- an FMI 2 Co-Simulation FMU that declares ``canInterpolateInputs`` gets the input's value at t
  and its first ``order`` time derivatives (``fmi2SetRealInputDerivatives``, FMI 2.0 sec.
  4.2.1), and follows the polynomial inside its step;
- any other FMU gets, as a constant, the polynomial's mean over [t, t + h]
  (``u + u' h / 2 + u'' h^2 / 6``), which integrates the polynomial exactly over the step;
- Python components (controllers, sources) sample their inputs at t and are left as they are.

At the first points fewer values are known and the order used drops to what they allow.  The
value each FMU was fed at t + h (the polynomial there, or the step mean) is what the step-size
control's ``defect`` estimate compares the sources' outputs at t + h with (``defects``,
``cosim.master.step_control``).  PyFMI's master
(``extrapolation_order``) does the same through input derivatives only, and falls back to order 0
for FMUs that cannot interpolate; libcosim has no extrapolation.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from cosim.core.system import SystemStructure

#: highest extrapolation order
MAX_ORDER = 2


class InputExtrapolation:
    """Extrapolates every connection's source output; ``order`` 0, 1 or 2."""

    def __init__(self, system: SystemStructure, order: int):
        self.order = int(order)
        comps = system.components
        #: the connections' distinct sources (component, output), in connection order
        self.sources = list(dict.fromkeys((c.src, c.src_var) for c in system.connections))
        index = {s: i for i, s in enumerate(self.sources)}
        #: connections into components that hold their inputs over a step (FMUs), per component:
        #: (component, interpolates, [(input, source index, factor)])
        self._targets: list[tuple[Any, bool, list[tuple[str, int, float]]]] = []
        for name, comp in comps.items():
            links = [(c.dst_var, index[(c.src, c.src_var)], c.factor)
                     for c in system.connections if c.dst == name]
            if links and not comp.samples_at_step_start:
                self._targets.append((comp, bool(getattr(comp, "interpolates_inputs", False)), links))
        self._get = [(comps[s], v) for s, v in self.sources]
        #: the communication points (s) and source values of the history, newest last
        self._times: list[float] = []
        self._values: list[np.ndarray] = []
        #: derivatives of order 1..order of each source at the current point, shape (order, n)
        self._ders = np.zeros((0, len(self.sources)))
        self._t = 0.0

    def values(self) -> np.ndarray:
        """The sources' current outputs, shape (n_sources,)."""
        return np.array([float(c.outputs[v]) for c, v in self._get])

    def record(self, t: float) -> None:
        """Keep the sources' outputs at the communication point t (s); points at or after t
        (a rejected step being retried) are dropped first."""
        while self._times and self._times[-1] >= t - 1e-12 * max(1.0, abs(t)):
            self._times.pop()
            self._values.pop()
        self._times.append(float(t))
        self._values.append(self.values())
        del self._times[:-(self.order + 1)], self._values[:-(self.order + 1)]
        self._t = float(t)
        self._ders = derivatives(self._times, self._values, self.order)

    def predicted(self, h: float) -> np.ndarray:
        """The polynomial's value at t + h for every source, shape (n_sources,)."""
        y = self._values[-1].copy()
        for k, d in enumerate(self._ders, 1):
            y += d * h ** k / _FACT[k]
        return y

    def defects(self, h: float) -> tuple[np.ndarray, np.ndarray]:
        """After the step over h: (each link's source output at t + h, the value its FMU was fed
        at t + h: the polynomial there, or the step mean for FMUs that cannot interpolate)."""
        y, fed = self.values(), []
        ends = self.predicted(h)
        means = self._values[-1] + sum((d * h ** k / _FACT[k + 1] for k, d in enumerate(self._ders, 1)),
                                       np.zeros(len(self.sources)))
        for _, interpolates, links in self._targets:
            fed += [(i, ends[i] if interpolates else means[i]) for _, i, _ in links]
        index = [i for i, _ in fed]
        return y[index], np.array([v for _, v in fed])

    def apply(self, t: float, h: float) -> None:
        """After the inputs were routed at t: record the point, then give each FMU its inputs'
        derivatives or their mean over [t, t + h] (see the module docstring)."""
        self.record(t)
        if not len(self._ders):
            return
        for comp, interpolates, links in self._targets:
            if interpolates:
                comp.set_input_derivatives({var: [f * d[i] for d in self._ders] for var, i, f in links})
                continue
            for var, i, f in links:  # mean of sum_k d_k tau^k / k! over [0, h]: d_k h^k / (k+1)!
                comp.inputs[var] += f * sum(d[i] * h ** k / _FACT[k + 1] for k, d in enumerate(self._ders, 1))


_FACT = [1.0, 1.0, 2.0, 6.0]


def derivatives(times: list[float], values: list[np.ndarray], order: int) -> np.ndarray:
    """Time derivatives 1..p at the newest point of the polynomial through the points
    (Newton divided differences), p = min(order, len(times) - 1); shape (p, n)."""
    p = min(order, len(times) - 1)
    if p <= 0:
        return np.zeros((0, len(values[-1]) if values else 0))
    t0, t1 = times[-1], times[-2]
    f01 = (values[-1] - values[-2]) / (t0 - t1)
    if p == 1:
        return np.array([f01])
    t2 = times[-3]
    f12 = (values[-2] - values[-3]) / (t1 - t2)
    f012 = (f01 - f12) / (t0 - t2)
    return np.array([f01 + f012 * (t0 - t1), 2.0 * f012])
