"""System structure: the components a run steps and the connections between them.

- ``Connection``: ``src.src_var -> dst.dst_var`` (an output routed to an input);
- ``Event``: at ``time`` (s) set ``component.variable = value`` (applied by
  ``cosim.manipulators.EventManipulator``);
- ``SystemStructure``: components by name (insertion order is the scenario's order) and
  connections; it routes outputs to inputs (``route(name)``) and orders the components for
  gauss-seidel (``gauss_seidel_order``): a topological order of the connection graph, where cycles
  are cut at edges leaving a component without direct feedthrough (its outputs at t are its state,
  independent of its inputs at t).  A cycle made only of feedthrough components is an algebraic
  loop: ``AlgebraicLoopError`` (bad input, exit 2), never silently cut.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

from cosim.component import Component
from cosim.errors import AlgebraicLoopError


@dataclass(frozen=True)
class Connection:
    """``src.src_var -> dst.dst_var``, the value mapped as ``factor * value + offset`` (SSP
    linear transformations and unit conversions; the identity by default)."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    factor: float = 1.0
    offset: float = 0.0

    def __str__(self) -> str:
        return f"{self.src}.{self.src_var} -> {self.dst}.{self.dst_var}"


@dataclass(frozen=True)
class Event:
    """At ``time`` (s) set ``component.variable = value`` (a parameter or an unconnected input)."""

    time: float
    component: str
    variable: str
    value: Any


class SystemStructure:
    """Named components and the connections between them, with the routing tables built once."""

    def __init__(self, components: dict[str, Component], connections: Iterable[Connection]):
        self.components = components
        self.connections = list(connections)
        #: per destination component: (dst_var, source component, src_var)
        self._routes: dict[str, list[tuple[str, Component, str]]] = {n: [] for n in components}
        #: per destination component, the connections with a linear map:
        #: (dst_var, factor, offset, source component, src_var)
        self._mapped: dict[str, list[tuple[str, float, float, Component, str]]] = {n: [] for n in components}
        for c in self.connections:
            if c.factor == 1.0 and c.offset == 0.0:
                self._routes[c.dst].append((c.dst_var, components[c.src], c.src_var))
            else:
                self._mapped[c.dst].append((c.dst_var, c.factor, c.offset, components[c.src], c.src_var))

    def route(self, name: str) -> None:
        """Set the inputs of component ``name`` from the current outputs of its sources."""
        routes, mapped = self._routes[name], self._mapped[name]
        if routes:
            self.components[name].set_inputs({dv: src.outputs[sv] for dv, src, sv in routes})
        if mapped:
            self.components[name].set_inputs({dv: f * src.outputs[sv] + o for dv, f, o, src, sv in mapped})

    def gauss_seidel_order(self) -> list[str]:
        """Components in an order where each reads what its predecessors just produced."""
        names = list(self.components)
        edges = {(c.src, c.dst) for c in self.connections if c.src != c.dst}
        order = _toposort(names, edges)
        if order is None:
            # cut edges that leave components without direct feedthrough, then retry
            kept = {(a, b) for a, b in edges if self.components[a].feedthrough}
            order = _toposort(names, kept)
            if order is None:
                cycle = _find_cycle(names, kept)
                raise AlgebraicLoopError(
                    "algebraic loop of direct-feedthrough components that gauss-seidel cannot "
                    f"order: {' -> '.join(cycle + cycle[:1])}"
                )
        return order


def _toposort(names: list[str], edges: set[tuple[str, str]]) -> list[str] | None:
    """Kahn's algorithm, stable in the given name order; None if there is a cycle."""
    indeg = {n: 0 for n in names}
    for _, b in edges:
        indeg[b] += 1
    order, ready = [], [n for n in names if indeg[n] == 0]
    while ready:
        n = ready.pop(0)
        order.append(n)
        for a, b in sorted(edges, key=lambda e: names.index(e[1])):
            if a == n:
                indeg[b] -= 1
                if indeg[b] == 0:
                    ready.append(b)
    return order if len(order) == len(names) else None


def _find_cycle(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """One cycle of the graph as a list of names (empty if none)."""
    succ = {n: [b for a, b in edges if a == n] for n in names}
    state: dict[str, int] = {}
    stack: list[str] = []

    def dfs(n):
        state[n] = 1
        stack.append(n)
        for m in succ[n]:
            if state.get(m) == 1:
                return stack[stack.index(m):]
            if m not in state:
                found = dfs(m)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in names:
        if n not in state:
            found = dfs(n)
            if found:
                return list(found)
    return []
