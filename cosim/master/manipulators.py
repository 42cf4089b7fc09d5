"""Manipulators: change the simulation at a communication point, before anything reads or steps.

The contract (libcosim's ``manipulator``): ``step_commencing(t)`` is called by ``Execution`` at
every communication point t (s), before the algorithm routes or steps there.

``EventManipulator`` applies scenario events: each ``Event`` sets a parameter or an unconnected
input at the first communication point at or after its time (within 1e-9 steps).
"""
from __future__ import annotations

from typing import Iterable, Protocol

from cosim.core.system import Event, SystemStructure
from cosim.master.algorithms import invoke


class Manipulator(Protocol):
    def step_commencing(self, t: float) -> None:
        """Act on the components at communication point ``t`` (s)."""


class EventManipulator:
    """Applies ``events`` (sorted by time) at the first communication point at or after each."""

    def __init__(self, system: SystemStructure, events: Iterable[Event], step: float):
        self.system = system
        self.events = sorted(events, key=lambda e: e.time)
        self._tol = 1e-9 * float(step)
        self._next = 0

    def step_commencing(self, t: float) -> None:
        if self._next >= len(self.events) or self.events[self._next].time > t + self._tol:
            return  # nothing due: the common case, decided in one comparison
        while self._next < len(self.events) and self.events[self._next].time <= t + self._tol:
            e = self.events[self._next]
            c = self.system.components[e.component]
            if e.variable in c.inputs:
                invoke(c, t, lambda: c.set_inputs({e.variable: _typed(c.inputs[e.variable], e.value)}),
                       check=False)
            else:
                invoke(c, t, c.set_parameter, e.variable, e.value, check=False)
            self._next += 1


def _typed(current, value):
    """An event's value for an input that holds ``current``: a number for a float input (TOML
    integers included); any other kind (integer, Boolean, String, Binary as hex) as given, for
    the component to check and convert (an FMU refuses what its type cannot hold)."""
    if isinstance(current, float) and isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value
