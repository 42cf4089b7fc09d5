"""Error-controlled communication step: estimate the coupling error, reject and redo, adapt h.

``simulation.step_control = { rtol, atol, min_step, max_step, method }`` (the first step is
``simulation.step``).  Before each step every component's state is saved; after it the error of
the coupling signals (every connection's source output y) is estimated and scaled,

    err = sqrt(mean(((y - y_ref) / (atol + rtol |y|))^2)),

then the step is accepted when ``err <= 1`` (or the step is already ``min_step``), otherwise every
component is restored (``get_state``/``set_state``) and the step taken again with a smaller h.
The next step is ``h * clip(0.9 err^(-1/q), 0.2, 5)`` (at most h after a rejection), within
[min_step, max_step], and never past the stop time or the next event.

Two estimates (``method``):
- ``"defect"`` (default, jacobi, one step per point): for every connection into an FMU, y is the
  source's output at t + h and y_ref what the FMU was fed at t + h (``cosim.master.extrapolation``,
  order p = ``simulation.extrapolation``: the polynomial there, or for an FMU that cannot
  interpolate inputs the step mean; p = 0: the value at t), i.e. how far the input the FMU
  followed over the step ended from what its source then produced; O(h^(p+1)), q = p + 1.
- ``"doubling"`` (three steps per point): y_ref is the result of one step of h, y of two of h/2
  from the same state (the rows of t and t + h/2 are kept); q = p + 2.  This is PyFMI's master
  (``error_controlled``: step doubling on the connection outputs, Jacobi only).
libcosim's ``ecco_algorithm`` (Sadjina et al.) instead estimates the energy residual on declared
power bonds, adapts h with a PI controller and never rejects a step (no state saving).

Every component must save and restore its state (outputs included): an FMU that declares
``canGetAndSetFMUstate``; a Python component only if it implements ``get_state``/``set_state``
(none of the bundled ones does, since a rejected step would have to undo what a controller
learnt or logged) -- otherwise ``check`` refuses the run with one line naming it.  Multi-rate
components (``rate`` > 1) are refused too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cosim.core.component import Component
from cosim.core.errors import InputError, Interrupted
from cosim.master.extrapolation import MAX_ORDER, InputExtrapolation

METHODS = ("defect", "doubling")
#: safety factor and bounds of the step-size change per step (Hairer, Norsett & Wanner, II.4)
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 5.0


@dataclass(frozen=True)
class StepControl:
    """Tolerances and bounds of the error-controlled step (see the module docstring).

    rtol, atol: relative and absolute tolerance of the coupling signals (atol in their units);
    min_step, max_step: bounds of the communication step, s (None: first step / 1000, and the
    run's length); method: "defect" or "doubling"."""

    rtol: float = 1e-3
    atol: float = 1e-6
    min_step: float | None = None
    max_step: float | None = None
    method: str = "defect"

    @classmethod
    def parse(cls, spec: Any, where: str = "simulation.step_control") -> "StepControl":
        """From a scenario table; InputError naming the key for anything wrong."""
        if not isinstance(spec, dict):
            raise InputError(f"{where} must be a table like {{ rtol = 1e-3, atol = 1e-6 }}")
        known = ("rtol", "atol", "min_step", "max_step", "method")
        for key, value in spec.items():
            if key not in known:
                raise InputError(f"{where}.{key}: unknown key; known: {', '.join(known)}")
            if key == "method":
                if value not in METHODS:
                    raise InputError(f"{where}.method must be one of {', '.join(METHODS)}, got {value!r}")
            elif isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
                    or not math.isfinite(value):
                raise InputError(f"{where}.{key} must be a positive number, got {value!r}")
        values: dict[str, Any] = {k: (v if k == "method" else float(v)) for k, v in spec.items()}
        sc = cls(**values)
        if sc.min_step is not None and sc.max_step is not None and sc.min_step > sc.max_step:
            raise InputError(f"{where}: min_step {sc.min_step:g} s is above max_step {sc.max_step:g} s")
        return sc


def check(components: dict[str, Component]) -> None:
    """InputError (one line) when the system cannot run with step control."""
    for name, c in components.items():
        if not can_save_state(c):
            raise InputError(
                f"simulation.step_control: component '{name}' ({type(c).__name__}) cannot save and "
                "restore its state, which rejecting a step needs (an FMU must declare "
                "canGetAndSetFMUstate; a Python component must implement get_state/set_state)")
        if c.rate != 1:
            raise InputError(f"simulation.step_control: component '{name}' has rate = {c.rate}; "
                             "step control needs every component stepping every step")


def attach(ex, control: StepControl | None, order: int) -> "StepController | None":
    """Set up extrapolation and step control on the ``Execution`` ``ex``: the controller that
    runs its loop, or None for fixed steps.  InputError when the system cannot take part."""
    if order not in range(MAX_ORDER + 1):
        raise InputError(f"simulation.extrapolation must be 0, 1 or 2, got {order!r}")
    name = ex.algorithm.name
    if order and name != "jacobi":
        raise InputError("simulation.extrapolation needs algorithm = 'jacobi'")
    extrap = InputExtrapolation(ex.system, order)
    if order:
        ex.algorithm.extrapolation = extrap
    if control is None:
        return None
    check(ex.components)
    if control.method == "defect" and name != "jacobi":
        raise InputError("simulation.step_control.method = 'defect' needs algorithm = 'jacobi' "
                         "(gauss-seidel feeds fresh values forward); use method = 'doubling'")
    return StepController(control, extrap)


def can_save_state(c: Component) -> bool:
    """True when ``c`` declares it can save and restore its state."""
    declared = getattr(c, "can_save_state", None)
    if callable(declared):
        return bool(declared())
    return type(c).get_state is not Component.get_state


class StepController:
    """Runs the master loop of an ``Execution`` with an error-controlled step.

    Counts: ``accepted`` and ``rejected`` steps, ``component_steps`` (every component step
    taken, rejected ones included), ``steps`` (the accepted step sizes, s)."""

    def __init__(self, control: StepControl, extrapolation: InputExtrapolation):
        self.control, self.extrap = control, extrapolation
        self.accepted = self.rejected = self.component_steps = 0
        self.steps: list[float] = []

    def figures(self) -> dict[str, float]:
        """What the run's metrics.json reports under ``step_control``."""
        return {"accepted_steps": self.accepted, "rejected_steps": self.rejected,
                "component_steps": self.component_steps,
                "min_step_s": min(self.steps, default=0.0), "max_step_s": max(self.steps, default=0.0)}

    def run(self, ex, manipulators: list, interrupts) -> None:
        """From ex.t0 to ex.t_end: rows recorded at every accepted point (``ex._notify``)."""
        ctl, alg = self.control, ex.algorithm
        h_min = ctl.min_step or ex.h / 1000
        h_max = ctl.max_step or (ex.t_end - ex.t0)
        t, h, n = ex.t0, min(ex.h, h_max), 0
        q = self.extrap.order + (2 if ctl.method == "doubling" else 1)
        while t < ex.t_end - 1e-12 * ex.h:
            if interrupts.signum is not None:
                raise Interrupted(interrupts.signum, t)
            ex.time, ex.steps_done = t, n
            for man in manipulators:
                man.step_commencing(t)
            h = max(min(h, ex.t_end - t, _to_next_event(manipulators, t) or h), 1e-15)
            at_min = h <= h_min * (1 + 1e-9)
            err, rows = self._attempt(ex, alg, n, t, h, at_min)
            accept = err <= 1.0 or at_min
            if accept:
                for tr, row in rows:
                    ex._notify(tr, row)
                self.accepted += 1
                self.steps.append(h)
                t, n = t + h, n + len(rows)
            else:
                self.rejected += 1
            fac = SAFETY * err ** (-1.0 / q) if err > 0 else FAC_MAX
            fac = min(max(fac, FAC_MIN), FAC_MAX if accept else 1.0)
            h = min(max(h * fac, h_min), h_max)
        ex.time, ex.steps_done = ex.t_end, n

    def _attempt(self, ex, alg, n: int, t: float, h: float, at_min: bool) -> tuple[float, list]:
        """One try from t over h: (scaled error, [(t, row), ...] of the points it passed);
        every component restored to t when the error is above 1 (unless ``at_min``: the step
        is already the smallest allowed and is kept)."""
        comps = ex.components
        saved = {name: (c.get_state(), dict(c.outputs)) for name, c in comps.items()}
        try:
            alg.h = h
            if alg.extrapolation is not self.extrap:  # else jacobi records it as it extrapolates
                self.extrap.record(t)
            row = alg.do_step(n, t)
            self.component_steps += len(comps)
            rows = [(t, row)]
            if self.control.method == "defect":
                y, ref = self.extrap.defects(h)
            else:
                ref = self.extrap.values()
                _restore(comps, saved)
                alg.h = h / 2
                rows = [(t, alg.do_step(n, t)), (t + h / 2, alg.do_step(n + 1, t + h / 2))]
                self.component_steps += 2 * len(comps)
                y = self.extrap.values()
            err = scaled_error(y, ref, self.control.rtol, self.control.atol)
            if err > 1.0 and not at_min:
                _restore(comps, saved)
            return err, rows
        finally:
            for name, c in comps.items():
                c.free_state(saved[name][0])


def _restore(comps: dict[str, Component], saved: dict) -> None:
    for name, c in comps.items():
        state, outputs = saved[name]
        c.set_state(state)
        c.outputs.update(outputs)


def scaled_error(y: np.ndarray, ref: np.ndarray, rtol: float, atol: float) -> float:
    """RMS of (y - ref) / (atol + rtol max(|y|, |ref|)); 0 for no signals."""
    if not len(y):
        return 0.0
    scale = atol + rtol * np.maximum(np.abs(y), np.abs(ref))
    return float(np.sqrt(np.mean(((y - ref) / scale) ** 2)))


def _to_next_event(manipulators: list, t: float) -> float | None:
    """Time from t to the next pending event (s), or None."""
    times = [e.time for m in manipulators for e in getattr(m, "events", [])[getattr(m, "_next", 0):]
             if e.time > t]
    return min(times) - t if times else None
