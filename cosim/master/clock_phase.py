"""The clock phase of a communication point: the FMI 3.0 clocks of a run ticking together.

A clocked component (``is_clocked``: ``cosim.fmi.clocked.ClockedCoSimulation`` for Co-Simulation
in event mode, ``cosim.fmi.scheduled_component.ScheduledFMU`` for Scheduled Execution) shows its
input clocks as inputs and its output clocks as outputs (1.0 at the communication point where
the clock ticked, 0.0 elsewhere).  ``ClockPhase.at(t)``, called by the algorithm at every
communication point before the row of t is taken (and once after initialization, at the start
time), visits the clocked components in the order of the clock connections
(``a.outClock -> b.inClock``: a before b) and gives each the input clocks that tick at t:

- its time-based ticks (``known_ticks(start, stop)``, ``cosim.fmi.clock_vars.input_ticks``:
  periodic clocks, the scenario's ``clock_ticks`` of triggered clocks), and countdown clocks the
  FMU scheduled earlier;
- the input clocks connected to an output clock that ticked at t in a component visited before.

Each component with a tick routes its inputs from the current outputs (a value produced at this
tick by a component before it arrives at the same tick), handles the tick
(``clock_event(t, clocks)``, which returns the countdown ticks it schedules later) and publishes
its outputs.  Ticks therefore happen at communication points only: a tick time that is not one
(a periodic clock, a listed tick, a countdown interval), a clocked component with ``step`` other
than the communication step, a cycle of clock connections, a clock connected to a variable that
is not a clock, or an error-controlled step raise an ``InputError`` (or, at run time, a
``ComponentError``) with one line.
"""
from __future__ import annotations

from cosim.core.errors import ComponentError, InputError
from cosim.core.system import SystemStructure, _find_cycle, _toposort
from cosim.master.algorithms import _translate

#: how far (in communication steps) a tick time may lie from a communication point
_ON_POINT = 1e-6


class ClockPhase:
    """The clocked components of ``system`` and their ticks over [start, stop) (s) for
    communication step ``step`` (s); see the module docstring."""

    def __init__(self, system: SystemStructure, start: float, stop: float, step: float):
        self.system, self.t0, self.h = system, float(start), float(step)
        comps = system.components
        self.clocked = [n for n, c in comps.items() if getattr(c, "is_clocked", False)]
        #: per clocked component: (source component, output clock, input clock)
        self.edges: dict[str, list[tuple[str, str, str]]] = {n: [] for n in self.clocked}
        for conn in system.connections:
            self._add_edge(conn)
        order = _toposort(self.clocked, {(s, d) for d, es in self.edges.items() for s, _, _ in es})
        if order is None:
            edges = {(s, d) for d, es in self.edges.items() for s, _, _ in es}
            cycle = _find_cycle(self.clocked, edges)
            raise InputError(f"the clock connections form a loop: {' -> '.join(cycle + cycle[:1])}")
        self.order = order
        #: communication step index -> component -> input clocks due then
        self.due: dict[int, dict[str, set[str]]] = {}
        for name in self.clocked:
            c = comps[name]
            if c.rate != 1:
                raise InputError(f"components.{name}.step: a clocked FMU steps with the "
                                 "communication step (its clocks tick at communication points)")
            for clock, times in c.known_ticks(self.t0, stop).items():
                for t in times:
                    self._schedule(name, clock, t, "ticks")
        self._last: int | None = None

    def _add_edge(self, conn) -> None:
        """Record a clock connection; InputError when it joins a clock to a non-clock."""
        comps = self.system.components
        src, dst = comps[conn.src], comps[conn.dst]
        src_clock = conn.src_var in getattr(src, "output_clocks", ())
        dst_clock = getattr(dst, "clocks", {}).get(conn.dst_var)
        dst_is_clock = dst_clock is not None and dst_clock.causality == "input"
        if src_clock != dst_is_clock:
            raise InputError(f"connection {conn}: a clock connects only to a clock "
                             "(an output clock to an input clock)")
        if not src_clock:
            return
        if dst_clock.variability != "triggered":
            raise InputError(f"connection {conn}: {conn.dst_var} is a {dst_clock.variability} "
                             "clock; only triggered input clocks can be driven by a connection")
        if conn.factor != 1.0 or conn.offset != 0.0:
            raise InputError(f"connection {conn}: a clock connection takes no factor or offset")
        self.edges[conn.dst].append((conn.src, conn.src_var, conn.dst_var))

    def _index(self, t: float, what: str) -> int:
        k = round((t - self.t0) / self.h)
        if abs((t - self.t0) / self.h - k) > _ON_POINT:
            raise InputError(f"{what} at t = {t:g} s, which is not a communication point "
                             f"(start {self.t0:g} s + k x step {self.h:g} s): clocks tick at "
                             "communication points only; choose a step that divides it")
        return k

    def _schedule(self, name: str, clock: str, t: float, how: str) -> None:
        k = self._index(t, f"components.{name}: clock {clock} {how}")
        self.due.setdefault(k, {}).setdefault(name, set()).add(clock)

    def at(self, t: float) -> None:
        """Handle every tick at communication point t (s); once per point."""
        k = round((t - self.t0) / self.h)
        if k == self._last:
            return
        self._last = k
        due, comps = self.due.pop(k, {}), self.system.components
        for name in self.order:
            c = comps[name]
            active = set(due.get(name, ()))
            active.update(dst_var for src, src_var, dst_var in self.edges[name]
                          if comps[src].outputs.get(src_var) == 1.0)
            if not active:
                continue
            try:
                self.system.route(name)
                self._later(name, t, c.clock_event(t, sorted(active)))
            except Exception as exc:  # a SimulationError naming the component and the time
                raise _translate(exc, name, t, "step") from exc

    def _later(self, name: str, t: float, later: dict[str, float]) -> None:
        """Schedule the countdown ticks ``later`` (clock -> time, s) that ``name`` set at t."""
        for clock, when in later.items():
            if when <= t:
                raise ComponentError(f"countdown clock {clock} set to tick at {when:g} s, "
                                     f"not after t = {t:g} s")
            try:
                self._schedule(name, clock, when, "(countdown) ticks")
            except InputError as exc:
                raise ComponentError(str(exc)) from None


def clock_phase_for(system: SystemStructure, start: float, stop: float, step: float,
                    step_control) -> ClockPhase | None:
    """The run's ``ClockPhase``, or None when no component has clocks; InputError for an
    error-controlled step (its steps do not land on the clocks' ticks)."""
    if not any(getattr(c, "is_clocked", False) for c in system.components.values()):
        return None
    if step_control is not None:
        raise InputError("simulation.step_control: clocked FMUs need fixed communication steps "
                         "(their clocks tick at communication points)")
    return ClockPhase(system, start, stop, step)
