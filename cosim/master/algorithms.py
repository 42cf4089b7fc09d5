"""Co-simulation algorithms: how one communication step is taken (strategy objects).

An algorithm owns the order in which components are set up and stepped, routes outputs to inputs
along the system's connections, and handles multi-rate components.  ``Execution`` (the master loop)
calls ``initialize(t0)`` once, ``do_step(n, t)`` for every communication point
``t = t0 + n h``, and ``finish(t_end)`` at the stop time; ``do_step`` and ``finish`` return the row
of the communication point they started from (component -> {variable: value}).

Time semantics (shared by both algorithms):
- each component steps every ``rate`` communication steps with step size ``rate * h``; a slow
  FMU's end-of-step values are published at its next due point, so no row shows a value from its
  future;
- the row for t holds each FMU's outputs at t and each Python component's outputs as it computed
  them at t (the command held over [t, t + h)); at the stop time, signal sources (no inputs) are
  sampled once more and controllers hold their last command.

``Jacobi``: signal sources (Python components without inputs) are evaluated at the point first,
so their value at t reaches every reader at t; then every due component reads the outputs of the
point (a snapshot before anyone steps), then all step.  ``GaussSeidel``: components step one after the other in the system's gauss-seidel
order, each reading what its predecessors just produced.

The hot path: when every component steps every communication step (no ``rate`` > 1), the lists of
sources, routed components and the stepping order are made once at ``initialize``, the routing is
one generated function (``SystemStructure.router``), and each component is stepped by
``step_untimed`` (its outputs checked finite by one C-level sum, the value-by-value check only
when that fails), or ``step_component``, which also accumulates its wall time, when the
execution measures component timing.
"""
from __future__ import annotations

import time as _time
from typing import Any, Callable

from cosim.core.component import Component, check_finite
from cosim.core.errors import ComponentError, CosimError, InputError, SimulationError, StepDiscarded
from cosim.core.system import SystemStructure
from cosim.master.initialization import settle

Row = dict[str, dict[str, float]]


def invoke(c: Component, t: float, fn: Callable, *args, phase: str = "step", check: bool = True) -> None:
    """Call ``fn(*args)`` of component ``c`` at simulated time ``t`` (s): its wall time is added to
    ``c.wall_time``, its outputs are checked finite, and any exception becomes a
    ``SimulationError`` naming ``c``, ``t`` and the reason -- or, for a ValueError/TypeError in
    ``phase == "setup"`` (a component refusing its settings), an ``InputError``."""
    w0 = _clock()
    try:
        fn(*args)
    except Exception as exc:
        raise _translate(exc, c.name, t, phase) from exc
    finally:
        c.wall_time += _clock() - w0
    if check and not _all_finite(c.outputs):
        _check_outputs(c, t, phase)


def step_component(c: Component, t: float, h: float) -> None:
    """``step_untimed`` with the step's wall time added to ``c.wall_time``."""
    w0 = _clock()
    try:
        step_untimed(c, t, h)
    finally:
        c.wall_time += _clock() - w0


def step_untimed(c: Component, t: float, h: float) -> None:
    """``invoke(c, t, c.step, t, h)`` without the generic call and the clock reads: the master's
    hot path (``step_component`` when ``Execution(component_timing=True)``)."""
    try:
        c.step(t, h)
    except Exception as exc:
        raise _translate(exc, c.name, t, "step") from exc
    outputs = c.outputs
    try:  # _all_finite, inlined
        s = sum(outputs.values())
        if s - s == 0:
            return
    except (TypeError, ValueError):
        pass
    _check_outputs(c, t, "step")


def _check_outputs(c: Component, t: float, phase: str) -> None:
    """SimulationError naming ``c``, ``t`` and the first non-finite output, if there is one."""
    try:
        check_finite(c)
    except ComponentError as exc:
        raise SimulationError(c.name, t, str(exc), phase) from None


_clock = _time.perf_counter


def _all_finite(outputs: dict) -> bool:
    """True when every output is a finite number, decided by one C-level sum (NaN or inf
    anywhere makes ``s - s`` NaN); False means "look closer" (a non-finite value, an overflow of
    the sum, or String/Binary outputs), which ``check_finite`` then decides value by value."""
    try:
        s = sum(outputs.values())
        return s - s == 0
    except (TypeError, ValueError):
        return False


#: how often a discarded step is halved before the run fails (2**10 sub-steps)
MAX_HALVINGS = 10


def step_with_rollback(c: Component, t: float, h: float, depth: int = 0) -> None:
    """``c.step(t, h)``; when the component discards it (``StepDiscarded``), restore the state
    saved before and take the step as two of h/2 (recursively, at most ``MAX_HALVINGS`` times),
    the inputs held.  The component must implement ``get_state``/``set_state``."""
    try:
        state = c.get_state()
    except NotImplementedError as exc:
        raise ComponentError(f"rollback needs a saved state: {exc}") from None
    try:
        try:
            c.step(t, h)
            return
        except StepDiscarded as exc:
            if depth >= MAX_HALVINGS:
                raise StepDiscarded(f"{exc}; still discarded after {MAX_HALVINGS} halvings of the step") from None
            c.set_state(state)
        setattr(c, "rollbacks", getattr(c, "rollbacks", 0) + 1)  # counted on the component
        step_with_rollback(c, t, h / 2, depth + 1)
        step_with_rollback(c, t + h / 2, h / 2, depth + 1)
    finally:
        c.free_state(state)


def _translate(exc: Exception, name: str, t: float, phase: str) -> CosimError:
    if isinstance(exc, SimulationError):
        return exc
    reason = str(exc) or type(exc).__name__
    if phase == "setup" and isinstance(exc, (ValueError, TypeError)) and not isinstance(exc, ComponentError):
        return InputError(f"components.{name}: {reason}")
    if not isinstance(exc, (RuntimeError, ValueError, ArithmeticError)):
        reason = f"{type(exc).__name__}: {reason}"
    return SimulationError(name, t, reason, phase)


def is_source(c: Component) -> bool:
    """A Python signal source: no inputs, outputs sampled at the start of its step."""
    return c.samples_at_step_start and not c.inputs


class Algorithm:
    """Base of the stepping strategies; subclasses choose the order and ``_advance``."""

    name = ""
    #: measure each component step's wall time (``c.wall_time``); set by ``Execution``
    timed = True

    def __init__(self, system: SystemStructure, step: float, rollback: bool = False):
        self.system = system
        self.h = float(step)
        #: re-run a discarded step from the saved state with smaller steps
        self.rollback = bool(rollback)
        self.order = self._order()
        #: end-of-step outputs of slow components, published at their next due point
        #: (the time its step ended, s; its outputs there)
        self._pending: dict[str, tuple[float, dict[str, float]]] = {}
        #: the row and due components of the communication step being taken
        self._row: Row | None = None
        self._due: list[str] = []
        #: (name, component) pairs in the system's order, made once at initialize
        self._items: list[tuple[str, Component]] = []
        #: when every component steps every communication step: the due list, and the
        #: sampled components among them (fixed, so computed once)
        self._every: list[str] | None = None
        self._every_sampled: list[str] = []
        #: polynomial extrapolation of the routed inputs (``cosim.master.extrapolation``; jacobi only)
        self.extrapolation: Any = None
        #: the clock ticks of FMI 3 clocked FMUs at each communication point
        #: (``cosim.master.clock_phase.ClockPhase``; None without clocks), set by ``Execution``
        self.clocks: Any = None

    def _order(self) -> list[str]:
        return list(self.system.components)

    def initialize(self, t0: float) -> None:
        """Set up every component in order (FMUs enter initialization mode), let the connected
        values settle at t0 (``cosim.master.initialization.settle``), then end initialization."""
        comps = self.system.components
        self._items = list(comps.items())
        # the hot path needs every component stepping every step, no rollback, no time-outs
        single_rate = not self.rollback and all(
            c.rate == 1 and getattr(c, "step_timeout", None) is None for c in comps.values())
        self._every = list(self.order) if single_rate else None
        self._every_sampled = [n for n in self.order if comps[n].samples_at_step_start]
        for name in self.order:
            invoke(comps[name], t0, comps[name].setup, t0, phase="setup")
        settle(self.system, t0, lambda c, t, fn, *a: invoke(c, t, fn, *a, phase="setup"))
        for name in self.order:
            invoke(comps[name], t0, comps[name].end_initialization, t0, phase="setup")
        if self.clocks is not None:
            self.clocks.at(t0)

    def do_step(self, n: int, t: float) -> Row:
        """Take communication step ``n`` from ``t`` to ``t + h``; the row for ``t``."""
        comps = self.system.components
        if self.clocks is not None:  # the ticks at t, before the row of t is taken
            self.clocks.at(t)
        due = self._every
        if due is None:
            due = [name for name in self.order if n % comps[name].rate == 0]
            for name in due:  # a slow FMU's end-of-step values become visible now
                if name in self._pending:
                    comps[name].outputs.update(self._pending.pop(name)[1])
        self._row = row = {name: c.outputs.copy() for name, c in self._items}
        self._due = due
        self._advance(due, t)
        if due is self._every and not self._every_sampled:  # no sampled component: as it is
            return row
        return self.interrupted_row()

    def interrupted_row(self) -> Row:
        """The row of the communication point being stepped (also when a component ended the
        run during the step): outputs at t, sampled components' commands computed at t."""
        comps = self.system.components
        row = self._row if self._row is not None else {n: dict(c.outputs) for n, c in comps.items()}
        sampled = self._every_sampled if self._due is self._every else \
            [name for name in self._due if comps[name].samples_at_step_start]
        for name in sampled:
            row[name] = comps[name].outputs.copy()
        return row

    def finish(self, t_end: float) -> Row:
        """The row at the stop time: sources sampled there; a slow component's pending outputs
        published if its step ended by then."""
        comps = self.system.components
        for name in self.order:
            c = comps[name]
            if is_source(c):
                invoke(c, t_end, c.step, t_end, 0.0)
        for name, (end, values) in self._pending.items():
            # a slow component whose last step ended by the stop time shows its end there; one
            # whose step reaches past the stop time keeps showing its held values (no row shows
            # a value from its future)
            if end <= t_end + 1e-9 * self.h:
                comps[name].outputs.update(values)
        self._pending.clear()
        return {name: dict(c.outputs) for name, c in comps.items()}

    def _advance(self, due: list[str], t: float) -> None:
        raise NotImplementedError

    def _step(self, name: str, t: float) -> None:
        """Step one component; a slow FMU (rate > 1) keeps showing its outputs at t until its
        next due point, t + rate h, where its end-of-step values are published (causal rows)."""
        c = self.system.components[name]
        if c.rate == 1 and not self.rollback and c.step_timeout is None:
            (step_component if self.timed else step_untimed)(c, t, self.h)  # the hot path
            return
        held = dict(c.outputs) if c.rate > 1 and not c.samples_at_step_start else None
        w0 = c.wall_time
        if self.rollback:
            invoke(c, t, step_with_rollback, c, t, c.rate * self.h)
        else:
            invoke(c, t, c.step, t, c.rate * self.h)
        if c.step_timeout is not None and c.wall_time - w0 > c.step_timeout:
            # an in-process step cannot be stopped, only reported once it returns
            raise SimulationError(name, t, f"the step took {c.wall_time - w0:.3g} s of wall time, "
                                           f"more than step_timeout = {c.step_timeout:g} s")
        if held is not None:
            self._pending[name] = (t + c.rate * self.h, dict(c.outputs))
            c.outputs.update(held)


class Jacobi(Algorithm):
    """All due components read the outputs of the communication point, then all step."""

    name = "jacobi"

    def _advance(self, due: list[str], t: float) -> None:
        # signal sources (no inputs) first: their value at t is known before anyone steps, so a
        # table drives an FMU with fmpy.simulate_fmu(input=...)'s timing
        if due is self._every:  # every component every step: the lists made at initialize
            h, step = self.h, step_component if self.timed else step_untimed
            for c in self._source_list:
                step(c, t, h)
            if self._route_all is not None:
                self._route_all()
            if self.extrapolation is not None:
                self.extrapolation.apply(t, h)
            for c in self._others:
                step(c, t, h)
            return
        comps = self.system.components
        sources = [name for name in due if is_source(comps[name])]
        for name in sources:
            self._step(name, t)
        for name in due:
            self.system.route(name)
        if self.extrapolation is not None:
            self.extrapolation.apply(t, self.h)
        for name in due:
            if name not in sources:
                self._step(name, t)

    def initialize(self, t0: float) -> None:
        super().initialize(t0)
        comps = self.system.components  # sources have no inputs: fixed once built
        self._source_list = [comps[n] for n in self.order if is_source(comps[n])]
        self._others = [comps[n] for n in self.order if not is_source(comps[n])]
        self._routed = [n for n in self.order if self.system.has_routes(n)]
        # one call routes them all (None: nothing to route)
        self._route_all = self.system.router(self._routed) if self._routed else None


class GaussSeidel(Algorithm):
    """Components step in connection order, each reading its predecessors' fresh outputs."""

    name = "gauss-seidel"

    def _order(self) -> list[str]:
        return self.system.gauss_seidel_order()

    def _advance(self, due: list[str], t: float) -> None:
        if due is self._every:  # every component every step: the list made at initialize
            h, step = self.h, step_component if self.timed else step_untimed
            for route, c in self._sequence:
                if route is not None:
                    route()
                step(c, t, h)
            return
        for name in due:
            self.system.route(name)
            self._step(name, t)

    def initialize(self, t0: float) -> None:
        super().initialize(t0)
        comps = self.system.components
        self._sequence = [(self.system.router([n]) if self.system.has_routes(n) else None, comps[n])
                          for n in self.order]


ALGORITHMS: dict[str, type[Algorithm]] = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel}


def make_algorithm(name: str, system: SystemStructure, step: float, rollback: bool = False) -> Algorithm:
    """The algorithm called ``name`` ("jacobi" or "gauss-seidel"); InputError otherwise."""
    if name not in ALGORITHMS:
        raise InputError(f"algorithm must be one of {', '.join(ALGORITHMS)}, got '{name}'")
    return ALGORITHMS[name](system, step, rollback)
